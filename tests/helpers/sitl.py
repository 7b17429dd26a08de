"""Start ``python -m sitl_sim`` as a subprocess for UDP tests, and always clean it up.

    from tests.helpers.sitl import start_sitl
    handle = start_sitl(tmp_path, 5, "--speedup", "4", "--fault", "loss:10")
    ...  # connect to udpin:127.0.0.1:{handle.api_port} (14540+N) or {handle.gcs_port} (24550+N here)
    handle.stop()                     # or: with start_sitl(...) as handle: ...

Ports. sitl-sim instance N binds 14580+N (API) and 18570+N (ground station), sends its API link to
14540+N and, as PX4 SITL, its ground-station link to 14550 for every instance, with system id N+1.
Tests must not share 14550, so ``start_sitl`` gives each instance its own ground-station destination
``--gcs-port 24550+N`` (:func:`private_gcs_port`) unless told ``gcs_port=PX4_GCS_PORT`` or another port.
The arithmetic that keeps one test's streams out of another test's sockets (N, M in 0..999):

- bound or listened to by tests: 14540+N (API clients), 14580+N and 18570+N (the SITL), 24550+N (ground
  stations): the ranges 14540..15539, 14580..15579, 18570..19569 and 24550..25549.
- the API stream 14540+N reaches another socket only at 14580+M with M = N-40 (another instance's API
  bind, read as commands), never at 18570+M (N would be 4030+M) nor at 24550+M. So no two instances 40
  apart may run at once. In use: the SITL suite 0..19 (the energy test also 60), the companion suite
  25..29, the simulated-time test 30, the operator suite 71..79, the MQTT suite 85..89, the sensor tests
  90..92, the teach / frame-check tests 101..105, the web suite 106..109, bench/web_jitter.py 110 and the
  campaign tests 160..167 (tests/campaign: 160..162 the local pool, 163..164 Ray). Their mirrors (N-40 and
  N+40: 40..59, 20, 100, 65..70, 31..39, 111..119, 45..49, 125..129, 50..52, 130..132, 61..65, 141..150,
  120..127, 200..207) must stay unused: pick new ranges outside both lists. ``companion campaign`` itself
  flies on 300 and up by default. A daemon's web page (TCP) listens on 28000+N, outside every range above
  and below the ephemeral ports.
- the ground-station stream 24550+N is inside no other range (24550 > 19569) and below Linux's ephemeral
  ports (32768..60999), so only instance N's own ground station receives it.
- 14550, PX4's shared ground-station port, is instance 10's API port: no test uses instance 10, and a test
  listening on 14550 (``gcs_port=PX4_GCS_PORT``) sorts what arrives there by system id, because processes
  that keep PX4's default (the operator demo's SITL) send there too.

The process runs in its own process group; :meth:`SitlHandle.stop` kills the whole group (SIGTERM, then
SIGKILL after a deadline). Use the ``sitl`` fixture of tests/sitl/conftest.py (or your own try/finally)
so that it is stopped even when a test fails. Its stderr goes to ``tmp_path / f"sitl-{N}.log"``.
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MAP = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
READY_MARK = "sitl-sim: ready"
PX4_GCS_PORT = 14550  # where PX4 SITL (and sitl-sim without --gcs-port) sends every instance's GCS link
PRIVATE_GCS_BASE = 24550


def private_gcs_port(instance: int) -> int:
    """The ground-station port ``start_sitl`` gives instance N by default: 24550+N (arithmetic above)."""
    return PRIVATE_GCS_BASE + instance


class SitlStartError(RuntimeError):
    """The SITL exited or did not report readiness before the deadline."""


@dataclass
class SitlHandle:
    proc: subprocess.Popen[bytes]
    instance: int
    log_path: Path
    args: tuple[str, ...] = field(default=())
    gcs_port: int = PX4_GCS_PORT  # where the SITL sends its ground-station link (listen here)
    system_id: int = 0  # its MAVLink system id (N+1 unless --sysid)

    @property
    def api_port(self) -> int:
        """Where API clients listen (MAVSDK ``udpin://0.0.0.0:PORT``, pymavlink ``udpin:127.0.0.1:PORT``)."""
        return 14540 + self.instance

    @property
    def api_bind_port(self) -> int:
        """Where the SITL listens on the API link (14580+N); send here to reach it directly."""
        return 14580 + self.instance

    @property
    def gcs_bind_port(self) -> int:
        return 18570 + self.instance

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        return self.proc.poll() is None

    def __enter__(self) -> SitlHandle:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGTERM the process group, SIGKILL it after ``timeout_s``; returns the exit status."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # stray children too
        except (ProcessLookupError, PermissionError):
            pass
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None


SITL_NICE = 4  # the SITL's nice value in the tests (see start_sitl)


def start_sitl(tmp_path: Path, instance: int, *args: str, map_path: Path | str | None = None,
               ready_timeout_s: float = 30.0, gcs_port: int | None = None) -> SitlHandle:
    """Start the SITL on instance ``instance`` and wait (with a deadline) for its readiness line.

    ``args`` are extra ``sitl-sim`` arguments (``--speedup``, ``--fault``, ``--dialect``, ``--sysid`` ...).
    The ground-station link goes to ``gcs_port`` (default :func:`private_gcs_port`; ``PX4_GCS_PORT`` for
    PX4's shared 14550). Raises :class:`SitlStartError` (with the SITL's stderr) if it exits or is not
    ready in time.
    """
    if gcs_port is None:
        gcs_port = private_gcs_port(instance)
    if "--gcs-port" in args:
        gcs_port = int(args[args.index("--gcs-port") + 1])
    elif gcs_port != PX4_GCS_PORT:
        args = (*args, "--gcs-port", str(gcs_port))
    system_id = int(args[args.index("--sysid") + 1]) if "--sysid" in args else instance + 1
    tmp_path = Path(tmp_path)
    tmp_path.mkdir(parents=True, exist_ok=True)
    log_path = tmp_path / f"sitl-{instance}.log"
    # The simulator yields the CPU to the software under test (``nice``): on a loaded test host a SITL that
    # gets less CPU runs behind real time (it never catches up more than MAX_CATCH_UP_S), which every
    # companion on the autopilot's clock follows, instead of the companion reacting late in simulated time.
    cmd = ["nice", "-n", str(SITL_NICE), sys.executable, "-m", "sitl_sim", "--map", str(map_path or DEFAULT_MAP),
           "--instance", str(instance), *args]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    log = open(log_path, "wb")  # noqa: SIM115 - closed below, the child keeps its own descriptor
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log, cwd=REPO_ROOT,
                                env=env, start_new_session=True)
    finally:
        log.close()
    handle = SitlHandle(proc, instance, log_path, tuple(args), gcs_port, system_id)
    deadline = time.monotonic() + ready_timeout_s
    while time.monotonic() < deadline:
        if READY_MARK in handle.log_text():
            return handle
        if proc.poll() is not None:
            raise SitlStartError(f"sitl-sim exited with {proc.returncode}: {handle.log_text().strip()}")
        time.sleep(0.05)
    handle.stop()
    raise SitlStartError(f"sitl-sim not ready within {ready_timeout_s} s: {handle.log_text().strip()}")


def instance_ports_free(n: int) -> bool:
    """The UDP ports of instance ``n`` (API client and bind, GCS bind, private GCS) are all free."""
    from companion.demo import port_free

    return all(port_free(port) for port in (14540 + n, 14580 + n, 18570 + n, private_gcs_port(n)))


@contextmanager
def held_instance(candidates: Sequence[int], worker_id: str = "master", *,
                  free: Callable[[int], bool] = instance_ports_free, wait_s: float = 180.0) -> Iterator[int]:
    """One of ``candidates``, held for the ``with`` block: a lock file per instance (several runs of the suite
    may share the machine) and its ports checked free with ``free``. Each xdist worker starts at its own
    candidate, so workers rarely wait for each other; raises RuntimeError after ``wait_s`` without one."""
    index = 0 if worker_id == "master" else int(worker_id.lstrip("gw") or 0)
    start = index % len(candidates)
    order = [*candidates[start:], *candidates[:start]]
    deadline = time.monotonic() + wait_s
    while True:
        for n in order:
            fh = open(f"/tmp/companion-tests-sitl-{n}.lock", "w")  # noqa: SIM115 - held for the block
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            if not free(n):
                fh.close()
                continue
            try:
                yield n
            finally:
                fh.close()
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"no free SITL instance among {tuple(candidates)} for {wait_s:g} s")
        time.sleep(0.5)
