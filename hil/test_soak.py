"""A short soak (bench/soak.py) in CI: a few board minutes of mixed patterns on a 9- and a
22-channel board with every soak check on: each corrupt-upload kind, limit-breaking tables,
e-stops, heartbeat losses, kills mid-run and mid-upload, flash power cuts, noisy uploads
(the watchdog reset is test_posix_watchdog's, and the 24 h soak's every 6th hour)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _soak_module():
    spec = importlib.util.spec_from_file_location("soak", ROOT / "bench" / "soak.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["soak"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.destructive
def test_a_short_soak_keeps_every_limit_every_table_and_every_telemetry_number(
    request, bdata, tmp_path, seed
):
    if bdata.kind != "posix":
        pytest.skip(
            f"{bdata.name}: the CI soak runs on posix (QEMU: bench/soak.py --board qemu)"
        )
    exe = Path(request.config.getoption("--sma-posix"))
    if not exe.exists():
        pytest.skip(
            f"posix port not built: {exe} missing (cmake --build --preset host)"
        )
    soak = _soak_module()
    s = soak.Soak("posix", 0.05, seed, tmp_path, exe, quiet=True)
    s.epochs = 2  # one on the 9-channel board, one on the 22-channel board
    s.light_per_epoch = 2  # each corrupt-upload kind once over the two epochs
    s.noise_per_epoch = 1
    s.noise_rate = (
        0.003  # the 1 % line is bench/soak.py's and test_noisy_link's; CI time
    )
    try:
        fig = s.run()
    finally:
        for b in s.boards.values():
            b.target.close()
    d = fig.as_json()
    soak.print_figures({**d, "ok": True, "error": None})
    assert d["simulated_hours"] >= 0.05
    assert d["violations"] == 0 and d["reference_mismatches"] == 0
    assert d["telemetry_gaps_clean"] == 0 and d["telemetry_lost_events"] == 0
    assert d["edges_checked"] > 1000 and d["pin_edges_compared"] > 0
    nonzero = {k: v for k, v in d["faults_injected"].items() if v}
    assert d["faults_recovered"] == nonzero
    kinds = set(d["faults_injected"])
    assert {
        "estop",
        "heartbeat_lost",
        "kill_mid_run",
        "kill_mid_upload",
        "flash_power_cut",
    } <= kinds
    refused = set(d["uploads_refused"])
    assert {"damaged", "announced-crc", "truncated", "channels"} <= refused
    # on the noisy line the host may give up (docs/reliability.md, found 2: a host bug)
    assert "damaged-noisy" in refused or d["noisy_gave_up"] > 0
    assert sum(k.startswith("limit:") for k in refused) >= 4
    assert d["noisy_corrupt_accepted"] == 0
    assert {p["board"] for p in d["processes"]} == {"posix-9", "posix-22"}
    assert all(p["fds_max"] == p["fds_first"] for p in d["processes"])
