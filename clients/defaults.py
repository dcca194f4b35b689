"""The client's defaults: the service's URL and how long one long-poll may be held.

Declared here, in a module that imports nothing, so that the command line's options can show
them without importing :mod:`clients.client` (and httpx); the client uses the same values.
"""

DEFAULT_URL = "http://127.0.0.1:8000"

#: How long the service may hold one request of :meth:`clients.client.SlipevoClient.wait` by
#: default, seconds.
WAIT_SECONDS = 25.0
