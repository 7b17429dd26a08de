"""``companion campaign``: random homes, random missions with faults (and people), each flown end to end
against the SITL, classified completed / aborted_safe / unsafe, reported, and replayable from its seed.

Pure: :mod:`.homes` (a home from a generator), :mod:`.draw` (a mission from its seed), :mod:`.classify`
(the outcome from the watcher's and the companion's records). Shell: :mod:`.runner` (one mission: SITL,
companion, watcher), :mod:`.pool` (workers), :mod:`.report` (JSON, markdown, plots), :mod:`.cli`.
Distribution and usage: docs/campaign.md.
"""
