"""Where Meshcat listens: `drake-hid run --meshcat` (and `--html`) serve on loopback only unless
`--meshcat_host` says otherwise, which warns (issue 20, item 1).

The CLI runs as a subprocess inside a network namespace that the test creates (`unshare --net`):
loopback up, and a second interface holding NAMESPACE_ADDRESS (198.51.100.7/24, TEST-NET-2, a
documentation range), a dummy one where the kernel has the module and otherwise one end of a
veth pair (this machine's kernel loads no modules). The test enters that namespace (`nsenter`
into the subprocess's) to connect to NAMESPACE_ADDRESS:PORT, which stands for the machine's
address as other machines see it, and to 127.0.0.1:PORT, which must accept to show that the
server was up. No packet leaves the namespace: nothing is sent to the machine's own addresses or
its network. The server's listening socket is also read from the kernel's table
(/proc/PID/net/tcp and tcp6, matched by the process's socket inodes): its address must be a
loopback one.

Without namespaces (not root, no unshare, nsenter or ip), the first test falls back to that
table in the machine's own namespace, plus a connection to 127.0.0.1; the tests that open the
server to other machines then skip, since outside a namespace they would open it on the
machine's real interfaces.

A `--meshcat` run's stdin is a pseudo-terminal, so it waits for Enter at its end (as on a
terminal) with the server up; the test probes, then presses Enter.
"""

import ipaddress
import json
import os
import pathlib
import pty
import re
import shutil
import subprocess
import sys
import threading
import time

import pytest

from drake_hid.viz.meshcat_host import MeshcatHostError, check_host, is_loopback_host

REPO = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "diagrams" / "scenarios.yaml"
NAMESPACE_ADDRESS = "198.51.100.7"
RUN = ["run", str(SCENARIOS), "--scenario_name", "momentum_balance", "--duration", "0.05",
       "--quiet"]
# Run inside the new namespace before the command ("$@"): lo up, NAMESPACE_ADDRESS on d0.
NAMESPACE_SETUP = (
    "set -e; ip link set lo up; "
    "ip link add d0 type dummy 2>/dev/null || "
    "{ ip link add d0 type veth peer name d1 && ip link set d1 up; }; "
    f"ip addr add {NAMESPACE_ADDRESS}/24 dev d0; ip link set d0 up; ")
# Connects to each (host, port) and GETs each URL, from wherever it runs; prints the outcomes.
PROBE = """
import json, socket, sys, urllib.request
out = {}
for host, port in json.loads(sys.argv[1]):
    try:
        socket.create_connection((host, port), timeout=3).close()
        out[host] = "accepted"
    except OSError as error:
        out[host] = f"refused: {error}"
for url in json.loads(sys.argv[2]):
    try:
        with urllib.request.urlopen(url, timeout=5) as response:
            out[url] = [response.status, "meshcat" in response.read().decode(errors="replace")]
    except OSError as error:
        out[url] = f"failed: {error}"
print(json.dumps(out))
"""
TIMEOUT_S = 120


def namespaces_work() -> bool:
    """Whether this process can create a network namespace with NAMESPACE_ADDRESS in it."""
    if not all(shutil.which(tool) for tool in ("unshare", "nsenter", "ip")):
        return False
    try:
        result = subprocess.run(["unshare", "--net", "sh", "-c", NAMESPACE_SETUP + "true"],
                                capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return result.returncode == 0


NAMESPACES = namespaces_work()
NEEDS_NAMESPACE = pytest.mark.skipif(
    not NAMESPACES, reason="cannot create a network namespace here (needs root, unshare, "
                           "nsenter, ip); outside one this would serve on the real interfaces")


class CliRun:
    """`drake-hid ARGS` as a subprocess (in a new network namespace if `namespace`), with its
    stdout and stderr read into lists as they come and its stdin a pseudo-terminal."""

    def __init__(self, args, namespace: bool):
        self.namespace = namespace
        self.master, slave = pty.openpty()
        command = [sys.executable, "-m", "drake_hid.cli", *args]
        if namespace:
            command = ["unshare", "--net", "sh", "-c", NAMESPACE_SETUP + 'exec "$@"', "sh",
                       *command]
        env = dict(os.environ, PYTHONPATH=str(REPO))
        # unshare and sh exec the command: self.process.pid is the CLI's own, in the namespace.
        self.process = subprocess.Popen(command, stdin=slave, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)
        os.close(slave)
        self.stdout, self.stderr = [], []
        self.threads = [threading.Thread(target=self._read, args=(stream, lines), daemon=True)
                        for stream, lines in ((self.process.stdout, self.stdout),
                                              (self.process.stderr, self.stderr))]
        for thread in self.threads:
            thread.start()

    @staticmethod
    def _read(stream, lines):
        for line in stream:
            lines.append(line)

    def wait_for(self, pattern, stream="stdout"):
        """The first match of `pattern` in the stream's lines, waiting for it; fails if the
        process ends or TIMEOUT_S passes first."""
        lines = self.stdout if stream == "stdout" else self.stderr
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            for line in list(lines):
                match = re.search(pattern, line)
                if match:
                    return match
            if self.process.poll() is not None:
                time.sleep(0.2)  # the reader threads' last lines
                if not any(re.search(pattern, line) for line in lines):
                    pytest.fail(f"the run exited ({self.process.returncode}) before printing "
                                f"{pattern!r}:\n{self.text()}")
            time.sleep(0.05)
        pytest.fail(f"no {pattern!r} after {TIMEOUT_S} s:\n{self.text()}")

    def probe(self, port, hosts, urls=()):
        """Connects to each host's `port` and GETs each URL, from inside the run's namespace
        (or from this machine without one); returns {host: "accepted" | "refused: ...",
        url: [status, page names meshcat] | "failed: ..."}."""
        command = [sys.executable, "-c", PROBE, json.dumps([[h, port] for h in hosts]),
                   json.dumps(list(urls))]
        if self.namespace:
            command = ["nsenter", f"--net=/proc/{self.process.pid}/ns/net", *command]
        result = subprocess.run(command, capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)

    def listening_addresses(self, port):
        """The local addresses of the run's TCP sockets listening on `port`, from the kernel's
        table of the process's own network namespace."""
        pid = self.process.pid
        inodes = set()
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[len("socket:["):-1])
        addresses = []
        for table in ("tcp", "tcp6"):
            for line in pathlib.Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
                fields = line.split()
                local, state, inode = fields[1], fields[3], fields[9]
                address_hex, port_hex = local.split(":")
                if state == "0A" and inode in inodes and int(port_hex, 16) == port:
                    # Each 32-bit word of the address is in host (little-endian) byte order.
                    raw = b"".join(bytes.fromhex(address_hex[i:i + 8])[::-1]
                                   for i in range(0, len(address_hex), 8))
                    addresses.append(ipaddress.ip_address(raw))
        return addresses

    def finish(self):
        """Presses Enter (the run waits for it at its end) and returns the exit code."""
        try:
            os.write(self.master, b"\n")
            return self.process.wait(timeout=TIMEOUT_S)
        finally:
            self.close()

    def close(self):
        """Kills the run if it is still going; idempotent."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        for thread in self.threads:
            thread.join(timeout=5)
        if self.master is not None:
            os.close(self.master)
            self.master = None

    def text(self):
        return "".join(self.stdout) + "".join(self.stderr)


def meshcat_url(run):
    match = run.wait_for(r"Meshcat: open (http://(\S+):(\d+)) in a browser")
    return match.group(1), match.group(2), int(match.group(3))


def test_meshcat_run_listens_on_loopback_only():
    """`run --meshcat` with no --meshcat_host: inside the namespace a connection to its port
    on NAMESPACE_ADDRESS is refused and one on 127.0.0.1 accepted; the printed URL
    (http://localhost:PORT) serves Meshcat's page; the kernel's table shows it listening on
    loopback addresses only; no warning; Enter ends it with 0. Without namespaces: the table
    and the loopback connection and URL only (see the module docstring)."""
    if not (NAMESPACES or pathlib.Path(f"/proc/{os.getpid()}/net/tcp").exists()):
        pytest.skip("neither a network namespace nor /proc/PID/net/tcp is available")
    run = CliRun([*RUN, "--meshcat"], namespace=NAMESPACES)
    try:
        url, host, port = meshcat_url(run)
        assert host == "localhost"
        run.wait_for(r"the run is recorded at")
        addresses = run.listening_addresses(port)
        assert addresses and all(a.is_loopback for a in addresses), addresses
        hosts = ["127.0.0.1", NAMESPACE_ADDRESS] if NAMESPACES else ["127.0.0.1"]
        reached = run.probe(port, hosts, [url])
        assert reached["127.0.0.1"] == "accepted", reached
        assert reached[url] == [200, True], reached
        if NAMESPACES:
            assert reached[NAMESPACE_ADDRESS].startswith("refused"), reached
        assert run.finish() == 0, run.text()
    finally:
        run.close()
    assert "drake-hid: warning" not in run.text()


@NEEDS_NAMESPACE
@pytest.mark.parametrize("host", ["0.0.0.0", NAMESPACE_ADDRESS])
def test_meshcat_host_opens_it_to_other_machines_with_a_warning(host):
    """`run --meshcat --meshcat_host HOST` (every interface, or the namespace's own address)
    accepts a connection on NAMESPACE_ADDRESS inside the namespace, serves Meshcat's page at
    the printed URL, and says on stderr that the server is reachable from other machines with
    no authentication."""
    run = CliRun([*RUN, "--meshcat", "--meshcat_host", host], namespace=True)
    try:
        url, printed_host, port = meshcat_url(run)
        # A wildcard's URL is localhost's: "http://0.0.0.0:PORT" is not an address to open.
        assert printed_host == ("localhost" if host == "0.0.0.0" else host)
        run.wait_for(r"the run is recorded at")
        reached = run.probe(port, [NAMESPACE_ADDRESS], [url])
        assert reached[NAMESPACE_ADDRESS] == "accepted", reached
        assert reached[url] == [200, True], reached
        assert run.finish() == 0, run.text()
    finally:
        run.close()
    warning = "".join(run.stderr)
    assert "drake-hid: warning: Meshcat listens on" in warning, warning
    assert "reachable from other machines, with no authentication" in warning, warning


@NEEDS_NAMESPACE
def test_html_run_records_on_loopback_only(tmp_path):
    """`run --html` alone (Drake records only into a live server) listens on loopback only
    while it runs: inside the namespace its port on 127.0.0.1 accepts (the server was up) and
    on NAMESPACE_ADDRESS refuses; it prints no URL to open, and writes the replay. The run is
    slowed (--realtime_rate 0.05: at least 1 s) so the probes find the server up."""
    html = tmp_path / "replay.html"
    run = CliRun([*RUN, "--html", str(html), "--realtime_rate", "0.05"], namespace=True)
    try:
        port = int(run.wait_for(r"Meshcat listening for connections at http://\S+:(\d+)",
                                stream="stderr").group(1))
        reached = run.probe(port, ["127.0.0.1", NAMESPACE_ADDRESS])
        assert reached["127.0.0.1"] == "accepted", reached
        assert reached[NAMESPACE_ADDRESS].startswith("refused"), reached
        assert run.process.wait(timeout=TIMEOUT_S) == 0, run.text()
    finally:
        run.close()
    assert "in a browser" not in run.text() and "drake-hid: warning" not in run.text()
    assert html.stat().st_size > 1_000_000


@pytest.mark.parametrize("args, message", [
    (["--meshcat", "--meshcat_host", ""], "--meshcat_host must be a host name or address"),
    (["--meshcat", "--meshcat_host", " localhost"], "--meshcat_host must not contain spaces"),
    (["--html", "x.html", "--meshcat_host", "http://localhost:7000"], "not a URL or host:port"),
    (["--meshcat_host", "localhost"], "--meshcat_host is the interface of the Meshcat server"),
])
def test_a_bad_meshcat_host_is_a_clear_error(args, message, tmp_path):
    """An empty or padded host, a URL, or --meshcat_host without --meshcat / --html exits 2
    with an error that says what is wrong, before any server starts."""
    result = subprocess.run([sys.executable, "-m", "drake_hid.cli", *RUN, *args],
                            capture_output=True, text=True, timeout=TIMEOUT_S, cwd=tmp_path,
                            env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr
    assert "Meshcat listening" not in result.stderr


def test_loopback_hosts_are_told_from_the_others():
    """`is_loopback_host` (after `check_host`): localhost, 127.0.0.0/8 and ::1 (bracketed or
    not) are loopback; the wildcards and any other address are not. No name is resolved."""
    for host in ("localhost", "127.0.0.1", "127.0.0.2", "::1", "[::1]"):
        assert is_loopback_host(check_host(host)), host
    for host in ("*", "0.0.0.0", "::", NAMESPACE_ADDRESS, "2001:db8::7"):
        assert not is_loopback_host(check_host(host)), host
    for bad in ("", "  ", "local host", "localhost:7000", "http://localhost"):
        with pytest.raises(MeshcatHostError):
            check_host(bad)
