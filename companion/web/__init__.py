"""The household's web page: an aiohttp server in its own thread, behind the household token.

:mod:`companion.web.auth` keeps the token (a 0600 file; ``companion token [--rotate]``),
:mod:`companion.web.server` runs the server thread, :mod:`companion.web.routes` answers the requests,
:mod:`companion.web.flights` reads the flight history, and ``static/`` holds the page (plain HTML, CSS and JS,
no build step, nothing from the internet). docs/web.md describes the page, the API and the security rules.
"""
