"""The node status says which forecast kernel runs: its last key-value ``native_kernel`` is
``true`` with the compiled kernel, ``false (PITCHSTAB_NATIVE=0)`` when the environment forces
numpy (a real node process over DDS, read from ``/diagnostics``)."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_flights import CONFIG_VEHICLES
from node_harness import CONFIG, RELIABLE_DEEP, NodeProcess, Probe, key_values

from pitchstab_ros.physics import native


def _node_status_values(tmp_path, name: str) -> list[tuple[str, str]]:
    probe = Probe(f"{name}_probe")
    got: list[DiagnosticArray] = []
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", got.append, RELIABLE_DEEP)
    files = [CONFIG / "pitchstab.yaml", CONFIG_VEHICLES / "finned_missile.yaml"]
    proc = NodeProcess(name, "", files, tmp_path / f"{name}.log")
    want = f"{name}: node"
    try:

        def node_status():
            return [s for a in got for s in a.status if s.name == want]

        ok = probe.spin_until(lambda: bool(node_status()) or not proc.alive(), 60.0)
        assert ok and proc.alive(), proc.log()[-3000:]
        status = node_status()[-1]
        assert key_values(status)  # the node's own status, with its key-values
        return [(kv.key, kv.value) for kv in status.values]
    finally:
        proc.stop()
        probe.close()


@pytest.mark.skipif(not native.ACTIVE, reason=f"no compiled kernel: {native.REASON}")
def test_node_status_ends_with_native_kernel_true(tmp_path):
    assert _node_status_values(tmp_path, "pitchstab_native_on")[-1] == ("native_kernel", "true")


def test_node_status_says_when_numpy_is_forced(tmp_path, monkeypatch):
    monkeypatch.setenv("PITCHSTAB_NATIVE", "0")
    values = _node_status_values(tmp_path, "pitchstab_native_off")
    assert values[-1] == ("native_kernel", "false (PITCHSTAB_NATIVE=0)")
