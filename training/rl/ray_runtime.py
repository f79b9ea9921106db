"""Ray, for the experiments that run trainings as Ray Tune trials (campaign --ray, tune).

Ray is the optional `cluster` extra: it is imported only inside these functions.
"""

from __future__ import annotations

import contextlib
import ctypes
import shutil
import signal
import socket
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from training import CONFIG_DIR

RAY_CONFIG = CONFIG_DIR / "ray.yaml"
_PR_SET_PDEATHSIG = 1


class RayUnavailableError(RuntimeError):
    """Ray is not installed, or the cluster at --address cannot be reached (one-line message)."""


def resources_per_trial(path: Path = RAY_CONFIG) -> dict[str, float]:
    """{"CPU": n, "GPU": m}: what one campaign trial asks a cluster for (locked keys)."""
    data = yaml.safe_load(path.read_text()) or {}
    if set(data) - {"resources_per_trial"}:
        raise ValueError(f"{path}: unknown keys {sorted(set(data) - {'resources_per_trial'})}")
    return parse_resources(data.get("resources_per_trial") or {}, str(path))


def parse_resources(raw: dict[str, Any], where: str) -> dict[str, float]:
    """{"cpu": 2, "gpu": 0} -> Ray's {"CPU": 2.0, "GPU": 0.0}; anything else is an error."""
    bad = set(raw) - {"cpu", "gpu"}
    if bad:
        raise ValueError(f"{where}: resources_per_trial: unknown keys {sorted(bad)}")
    out = {"CPU": float(raw.get("cpu", 1)), "GPU": float(raw.get("gpu", 0))}
    if out["CPU"] <= 0 or out["GPU"] < 0:
        raise ValueError(f"{where}: resources_per_trial needs cpu > 0 and gpu >= 0, got {raw}")
    return out


def die_with_parent() -> None:
    """preexec_fn of train.py under a trial: SIGTERM it when the trial's thread dies.

    A killed driver takes its Ray workers with it; without this their train.py would go on
    training unseen, and the next driver would start a second one on the same directory. SIGTERM
    (not SIGKILL) makes the runner save its checkpoint, so the next invocation resumes it.
    """
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def check_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast, in one line, when HOST:PORT does not answer (ray.init would retry for long)."""
    if address in ("auto", "local") or address.startswith("ray://"):
        return
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise RayUnavailableError(
            f"--address {address!r}: expected HOST:PORT, auto or ray://HOST:PORT"
        )
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise RayUnavailableError(f"no Ray cluster reachable at {address}: {exc}") from None


def require_ray() -> None:
    """RayUnavailableError (one line) unless the optional `cluster` extra is installed."""
    import importlib.util

    missing = [m for m in ("ray", "optuna") if importlib.util.find_spec(m) is None]
    if missing:
        raise RayUnavailableError(
            f"{' and '.join(missing)} not installed: pip install -e .[cluster]"
        )


@contextlib.contextmanager
def ray_runtime(address: str | None) -> Iterator[bool]:
    """Connect to `address`, or start a private local runtime; yields True when local.

    The local runtime has its own temp dir (no clash with anyone else's Ray on the machine) and
    one logical CPU, and is shut down on exit, Ctrl-C included.
    """
    require_ray()
    import ray

    temp_dir = None
    if address:
        check_address(address)
        try:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise RayUnavailableError(f"cannot connect to Ray at {address}: {first}") from None
    else:
        temp_dir = tempfile.mkdtemp(prefix="ray-", dir="/tmp")  # short: socket paths <108 chars
        ray.init(
            address="local",
            num_cpus=1,
            include_dashboard=False,
            _temp_dir=temp_dir,
            log_to_driver=False,
            configure_logging=False,
        )
    try:
        yield address is None
    finally:
        ray.shutdown()
        if temp_dir is not None:
            shutil.rmtree(temp_dir, ignore_errors=True)


def tune_run_config(storage: Path, name: str) -> Any:
    """Quiet RunConfig: our own lines report progress; Tune's state lands under `storage`."""
    from ray import tune

    return tune.RunConfig(
        name=name,
        storage_path=str(storage.resolve()),
        verbose=0,
        failure_config=tune.FailureConfig(max_failures=0),
    )
