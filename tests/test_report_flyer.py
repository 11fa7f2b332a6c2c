"""tombo reproduce --only flyer --quick end to end (slow: ~10 s): section 8 alone, its figures
pictures shown in the report, results.json with the section's numbers, the open-loop
trajectories written; and flyer with beyond in one --only."""

import json

import numpy as np
import pytest

from tombo_experiments.reproduce import check_only


@pytest.mark.slow
def test_reproduce_only_flyer_quick(tmp_path, cli):
    out = tmp_path / "repro"
    cli("reproduce", "--out", out, "--quick", "--only", "flyer")  # (exit 0, or it fails)
    report = (out / "REPORT.md").read_text()
    assert "## 8. The dragonfly flyer" in report and "## 1." not in report
    figures = sorted((out / "figures").glob("flyer_*.png"))
    assert len(figures) == 3
    for fig in figures:
        assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"(figures/{fig.name})" in report
    results = json.loads((out / "results.json").read_text())
    assert set(results) == {"wall_s", "flyer"}
    r = results["flyer"]
    assert r["quick"] is True and len(r["checks"]) >= 20 and r["deterministic"] is True
    assert all(abs(c["error"]) < 1e-6 for c in r["checks"] if c["stated"] is None)
    assert r["strongest"]["lift_over_weight"] == max(s["lift_over_weight"] for s in r["strokes"])
    assert r["strength_met"] == (r["strongest"]["lift_over_weight"] >= 1.5)
    assert abs(r["hover"]["lift_over_weight"] - 1.0) < 0.01 or r["hover"] == r["strongest"]
    for flight in r["open_loop"]:
        traj = np.load(flight["trajectory"], allow_pickle=False)
        assert len(traj["time"]) > 10 and np.isfinite(flight["power_w_per_kg_mean"])


def test_flyer_goes_alone_or_with_the_others():
    assert check_only(("flyer",)) == ("flyer",)
    assert check_only(("beyond", "flyer")) == ("beyond", "flyer")
    assert "flyer" in check_only(())  # the full run has it
    with pytest.raises(ValueError, match="every experiment of the seed"):
        check_only(("six", "flyer"))
