"""The room map's file format: fields, obstacles, walls with doors, zones, and the rules a map must keep.

:func:`mission.roommap.parse_map` is the entry point; docs/maps.md describes the format.
"""
