"""Test isolation for ROS 2: a distinct domain per run, loopback discovery, logs in a temp dir.

Set before anything imports rclpy, so every node of the run (and every child process, which
inherits the environment) is confined to this run. Under pytest-xdist (``./run test`` runs the
suite in two worker processes) each worker gets a domain of its own: the run's domain (a preset
``ROS_DOMAIN_ID`` or one drawn from the pid) for worker 0, that plus 111 per worker for the
others (kept within the 0-232 that DDS allows), so the workers' nodes never meet.

Also: a suite started in the background of a non-interactive shell (``nohup ./run test &``, a CI
step's ``cmd &``) inherits SIGINT *ignored*, and so would every command the tests start; the
tests that send SIGINT (Ctrl-C) to a command would then see it ignored. The run restores Python's
own handler, so its children start with SIGINT at its default, as under a user's terminal.
"""

import os
import signal
import tempfile

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _domain_id() -> str:
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    k = int(worker[2:]) if worker[2:].isdigit() else 0
    base = os.environ.get("PITCHSTAB_TEST_DOMAIN_BASE") or os.environ.get("ROS_DOMAIN_ID")
    base_id = int(base) if base and base.isdigit() else 1 + os.getpid() % 100
    # Children (xdist's workers among them) inherit the base, not a worker's own domain.
    os.environ["PITCHSTAB_TEST_DOMAIN_BASE"] = str(base_id)
    return str((base_id + 111 * k) % 233)


os.environ["ROS_DOMAIN_ID"] = _domain_id()
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="pitchstab_roslog_"))


def pytest_collection_modifyitems(session, config, items) -> None:
    """Files in order of cost, each file's tests kept together and in order: the workers
    (``--dist loadfile``) take whole files in this order, so the long ones start early and no
    worker is left alone with one at the end. A file's cost is the largest ``slow(seconds)``
    of its tests (``slow`` alone: 10 s), 0 without one."""
    cost: dict = {}
    for item in items:
        for m in item.iter_markers("slow"):
            cost[item.path] = max(cost.get(item.path, 0.0), float(m.args[0] if m.args else 10.0))
    items.sort(key=lambda item: -cost.get(item.path, 0.0))  # stable within a cost
