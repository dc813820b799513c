"""Starting a Meshcat server: on the loopback interface unless asked otherwise.

Drake's `StartMeshcat()` listens on every interface (host '*') with no authentication, so anyone
who reaches the machine's port sees the scene. Every Meshcat that drake-hid and its examples
start goes through `start_meshcat`, which binds `localhost` by default (Drake then listens on
127.0.0.1 only, or on ::1 only where /etc/hosts lists that first) and prints a warning on stderr
when given a host that other machines can reach.

Drake 1.51 has no Meshcat without a server: its constructor starts the websocket thread and
raises if it cannot listen, and the scene that `StaticHtml()` exports is kept on that thread. A
run that only writes an HTML replay therefore still listens while it lasts, on localhost.
"""

from __future__ import annotations

import ipaddress
import socket
import sys

from drake_hid.errors import DrakeHidError

DEFAULT_HOST = "localhost"
# Hosts that mean "every interface" to Drake (its empty host means the same, but an empty
# --meshcat_host is more likely a mistake than a wish, so it is refused).
WILDCARD_HOSTS = ("*", "0.0.0.0", "::")


class MeshcatHostError(DrakeHidError, ValueError):
    """A Meshcat host is not a host name or address, or Meshcat could not listen on it."""


def check_host(host: str, flag: str = "--meshcat_host") -> str:
    """The host Drake should listen on, from what a user gave as `flag`: a host name or an IP
    address (an IPv6 one may be in brackets), or '*' for every interface.

    Raises:
        MeshcatHostError: `host` is empty, has spaces, or is a URL or host:port.
    """
    if not isinstance(host, str) or not host.strip():
        raise MeshcatHostError(f"{flag} must be a host name or address (e.g. localhost, "
                               f"127.0.0.1, 0.0.0.0), got {host!r}")
    if host != host.strip() or any(c.isspace() for c in host):
        raise MeshcatHostError(f"{flag} must not contain spaces, got {host!r}")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if "/" in host or (":" in host and _ip_address(host) is None):
        raise MeshcatHostError(f"{flag} takes a host name or address, not a URL or host:port "
                               f"(Meshcat picks the first free port from 7000), got {host!r}")
    return host


def is_loopback_host(host: str) -> bool:
    """Whether a server listening on `host` (as `check_host` returns it) is reachable from this
    machine only: `localhost`, an address in 127.0.0.0/8 or ::1, or a name that resolves to
    loopback addresses only.

    Raises:
        MeshcatHostError: `host` is a name that does not resolve.
    """
    if host in WILDCARD_HOSTS:
        return False
    if host == DEFAULT_HOST:
        return True
    address = _ip_address(host)
    if address is not None:
        return address.is_loopback
    try:
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except socket.gaierror as error:
        raise MeshcatHostError(f"--meshcat_host {host!r} does not resolve: {error}") from None
    return all(ipaddress.ip_address(info[4][0].split("%")[0]).is_loopback for info in infos)


def start_meshcat(host: str = DEFAULT_HOST, port: int | None = None):
    """A `pydrake.geometry.Meshcat` listening on `host` (see `check_host`).

    Args:
        host: Interface to listen on; the default is this machine only. Any other (e.g.
            '0.0.0.0') prints a warning on stderr: the server is then reachable from other
            machines, with no authentication.
        port: As `MeshcatParams.port`: None for the first free one from 7000, 0 for an
            ephemeral one.

    Raises:
        MeshcatHostError: `host` is not valid, or Meshcat could not listen on it.
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    host = check_host(host)
    loopback = is_loopback_host(host)
    params = MeshcatParams(host=host)
    if port is not None:
        params.port = port
    # The URL Drake prints for a wildcard other than '*' or an IPv6 address is not one a
    # browser opens ("http://0.0.0.0:7000", "http://::1:7000").
    if host in WILDCARD_HOSTS:
        params.web_url_pattern = "http://localhost:{port}"
    elif ":" in host:
        params.web_url_pattern = "http://[{host}]:{port}"
    try:
        meshcat = Meshcat(params)
    except RuntimeError as error:
        raise MeshcatHostError(f"Meshcat could not listen on --meshcat_host {host!r} "
                               f"({error}): is it an address of this machine, and is a port "
                               f"free?") from None
    if not loopback:
        print(f"drake-hid: warning: Meshcat listens on {host!r} port {meshcat.port()}: it is "
              f"reachable from other machines, with no authentication (anyone who can connect "
              f"sees the scene). Leave out --meshcat_host to serve on localhost only.",
              file=sys.stderr, flush=True)
    return meshcat


def _ip_address(host: str):
    try:
        return ipaddress.ip_address(host)
    except ValueError:
        return None
