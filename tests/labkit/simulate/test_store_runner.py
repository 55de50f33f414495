"""The store, the local pool, the Dask path and resume after a kill, on real (tiny) pours."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from labkit.simulate import ReposeConfig, RunStore, run_many, run_repose, summarise_seeds
from labkit.simulate.runner import pour_grains
from labkit.simulate.store import run_key

ROOT = Path(__file__).resolve().parents[3]
# 40 Sile clumps from the quick preset's 20 mm drop: about a second a run once compiled
TINY = ReposeConfig(sand="Sile", friction=0.6, particle_count=40)


def test_store_put_get_replace_and_integrity(tmp_path):
    s = RunStore(tmp_path / "r.sqlite")
    s.put("a", config_hash="h", seed=1, version="v", config={"friction": 0.5},
          result={"mean_deg": 31.0}, arrays={"x_m": np.arange(3.0)}, log="l", wall_s=2.0)
    s.put("a", config_hash="h", seed=1, version="v", config={"friction": 0.5},
          result={"mean_deg": 32.0})
    assert len(s) == 1 and s.get("a")["result"]["mean_deg"] == 32.0
    assert s.check() == []
    # a second handle (another process in real use) sees the committed row
    assert RunStore(tmp_path / "r.sqlite").keys() == {"a"}


def test_run_key_depends_on_code_version_and_seed():
    assert run_key("h", 0, "v1") != run_key("h", 0, "v2")
    assert run_key("h", 0, "v1") != run_key("h", 1, "v1")


def test_run_repose_is_deterministic_and_measured():
    a = run_repose(TINY, 3)
    b = run_repose(TINY, 3)
    assert a.mean_deg == b.mean_deg and a.steps == b.steps     # same inputs + seed
    np.testing.assert_array_equal(a.x_m, b.x_m)
    assert a.particles_total == 40 and a.disks == 160          # 4-ball clumps
    assert a.settled and a.steps > 0 and a.simulated_s > a.settle_s > 0
    assert np.isfinite(a.mean_deg) and 0 < a.mean_deg < 60
    assert a.mean_deg == pytest.approx(0.5 * (a.left_deg + a.right_deg))


def test_run_many_store_reuse_and_local_pool(tmp_path):
    store = tmp_path / "runs.sqlite"
    runs = run_many([TINY], [0, 1], store=store, progress=False, workers=2)
    assert [r.seed for r in runs] == [0, 1] and not any(r.cached for r in runs)
    again = run_many([TINY], [0, 1], store=store, progress=False)
    assert all(r.cached for r in again)
    assert [r.mean_deg for r in again] == [r.mean_deg for r in runs]
    np.testing.assert_array_equal(again[1].x_m, runs[1].x_m)
    s = summarise_seeds(runs)
    assert s["seeds"] == 2
    assert s["spread_deg"] == pytest.approx(abs(runs[0].mean_deg - runs[1].mean_deg)
                                            / np.sqrt(2))


def test_dask_local_cluster_gives_the_same_runs(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    local = run_many([TINY], [5], progress=False, workers=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        via_dask = run_many([TINY], [5], scheduler=client, progress=False,
                            store=tmp_path / "d.sqlite")
        # the same tasks by address
        by_addr = run_many([TINY.with_params({"friction": 0.7})], [5],
                           scheduler=cluster.scheduler_address, progress=False)
    assert via_dask[0].mean_deg == local[0].mean_deg
    assert RunStore(tmp_path / "d.sqlite").keys() == {via_dask[0].key}
    assert by_addr[0].config.friction == 0.7 and np.isfinite(by_addr[0].steps)


SWEEP = textwrap.dedent("""
    import sys
    from labkit.simulate import ReposeConfig, run_many
    cfg = ReposeConfig(sand="Sile", friction=0.6, particle_count=40)
    run_many([cfg], list(range(6)), store=sys.argv[1], progress=False, workers=1)
""")


def test_resume_after_kill_recomputes_nothing_finished(tmp_path, monkeypatch):
    db = tmp_path / "runs.sqlite"
    script = tmp_path / "sweep.py"
    script.write_text(SWEEP)
    # pinned so that both processes key runs alike even while sources are being edited
    monkeypatch.setenv("LABKIT_CODE_VERSION", "resume-test")
    env = dict(os.environ, PYTHONPATH=str(ROOT), LABKIT_PROGRESS="0")
    proc = subprocess.Popen([sys.executable, str(script), str(db)], env=env,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            if db.exists():
                try:
                    if len(RunStore(db)) >= 2:
                        break
                except sqlite3.OperationalError:
                    pass
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGKILL)      # mid-sweep, no clean-up
    finally:
        proc.wait(30)
    store = RunStore(db)
    assert store.check() == []                   # no corrupt record
    done = {r["key"]: r["finished_utc"] for r in store.rows()}
    assert 2 <= len(done) < 6
    for rec in store.rows():
        json.dumps(rec["result"])                # every row is a whole record
    runs = run_many([TINY], list(range(6)), store=db, progress=False, workers=1)
    assert sum(r.cached for r in runs) == len(done)   # finished runs came from the store
    after = {r["key"]: r["finished_utc"] for r in RunStore(db).rows()}
    assert len(after) == 6
    assert all(after[k] == v for k, v in done.items())  # and were not rewritten


def test_clump_library_uses_the_sands_own_templates(tmp_path):
    # unit-area-ish templates (the runner renormalises): three balls for Sile, two for Meric
    lib = {"format": "dem-clump-library", "version": 1, "libraries": {
        "Sile": {"templates": [{"name": "s1", "disks": [[-0.3, 0, 0.3], [0, 0.1, 0.3],
                                                         [0.3, 0, 0.3]]}]},
        "Meric": {"templates": [{"name": "m1", "disks": [[-0.2, 0, 0.4], [0.2, 0, 0.4]]}]}}}
    path = tmp_path / "lib.json"
    path.write_text(json.dumps(lib))
    cfg = ReposeConfig(sand="Sile", friction=0.6, particle_count=40, clump_library=str(path),
                       balls_per_clump=3)
    run = run_repose(cfg, 0)
    assert run.disks == 3 * 40                    # every grain is a Sile three-ball clump
    assert np.all(np.bincount(run.clump[run.clump >= 0]) == 3)


def test_library_weights_set_each_templates_share_of_the_grains(tmp_path):
    # weights 0.8 / 0.2 (labkit clumps: each template's share of the sample's grains)
    lib = {"format": "dem-clump-library", "version": 1, "libraries": {"Sile": {"templates": [
        {"name": "a", "disks": [[-0.2, 0, 0.4], [0.2, 0, 0.4]], "weight": 0.8},
        {"name": "b", "disks": [[-0.3, 0, 0.3], [0.3, 0, 0.3]], "weight": 0.2}]}}}
    path = tmp_path / "lib.json"
    path.write_text(json.dumps(lib))
    cfg = ReposeConfig(sand="Sile", particle_count=2000, clump_library=str(path),
                       balls_per_clump=2).resolved()
    share = np.mean(pour_grains(cfg, 0).template == 0)
    # binomial sd sqrt(0.8 * 0.2 / 2000) = 0.0089: within 4 sd of 0.8
    assert abs(share - 0.8) < 4 * 0.0089


def test_drum_geometry_runs_measures_and_round_trips_the_store(tmp_path):
    # 60 two-ball clumps, soft contacts, a quarter turn measured: about a second a run
    cfg = ReposeConfig(sand="Sile", friction=0.5, particle_count=60, balls_per_clump=2,
                       geometry="drum", drum_froude=0.1, drum_turns=0.25,
                       contact={"youngs_modulus_pa": 3e5, "time_step_s": 5e-5,
                                "local_damping": 0.0, "restitution": 0.3})
    png = tmp_path / "drum.png"
    run = run_repose(cfg, 2, png_path=png)
    assert png.stat().st_size > 10_000
    assert 15.0 < run.mean_deg < 60.0 and run.mean_se_deg > 0
    # the two halves of the samples average to the mean (equal halves: 0.25 turns in
    # samples of 0.008 turns = 31 samples, split 16 + 15)
    assert np.isfinite(run.left_deg) and np.isfinite(run.right_deg)
    assert min(run.left_deg, run.right_deg) <= run.mean_deg <= max(run.left_deg,
                                                                  run.right_deg)
    assert run.particles == 60 and run.disks == 120 and run.lost == 0
    store = tmp_path / "runs.sqlite"
    (first,) = run_many([cfg], [2], store=store, progress=False, workers=1)
    (again,) = run_many([cfg], [2], store=store, progress=False, workers=1)
    assert again.cached and again.mean_deg == first.mean_deg == run.mean_deg
    with pytest.raises(Exception, match="drum_fill"):
        ReposeConfig(geometry="drum", drum_fill=0.7)
