"""The page's start-up error, importable without aiohttp (the CLI catches it for every command)."""


class WebError(Exception):
    """The page cannot be served; ``str`` is one line naming the address."""
