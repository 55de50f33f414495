"""The chain's cache, resume and failure isolation, on steps made for the test: each sums
the numbers of its sand's file, so results are known by hand (A.txt "1 2 3" -> 6)."""

import json

import pytest

from labkit.study import STUDY, ChainContext, Step, hash_path, run_chain

CALLS = []
INTERRUPT = set()  # sands whose "double" task raises KeyboardInterrupt (a user's Ctrl-C)


def _file_inputs(ctx, sand):
    spec = ctx.study.sand(sand)
    return {"file": hash_path(spec.sieve_sheet)}


def _sum_run(ctx, sand, upstream, workdir):
    CALLS.append(("sum", sand))
    text = ctx.study.sand(sand).sieve_sheet.read_text()
    return {"total": sum(float(x) for x in text.split())}


def _double_run(ctx, sand, upstream, workdir):
    if sand in INTERRUPT:
        raise KeyboardInterrupt
    CALLS.append(("double", sand))
    (workdir / "double.txt").write_text("written by the step")
    return {"value": 2 * upstream["sum"]["total"]}


def _all_run(ctx, target, upstream, workdir):
    CALLS.append(("all", target))
    return {"grand": sum(d["value"] for d in upstream["double"].values()),
            "sands": sorted(upstream["double"])}


def _no_inputs(ctx, target):
    return {}


STEPS = [
    Step("sum", "Sum", _sum_run, _file_inputs),
    Step("double", "Double", _double_run, _no_inputs, needs=("sum",)),
    Step("all", "All sands", _all_run, _no_inputs, needs=("double",), per_sand=False),
]


@pytest.fixture(autouse=True)
def _reset():
    CALLS.clear()
    INTERRUPT.clear()


def _by(results):
    return {(r.step, r.target): r for r in results}


def test_runs_then_reuses_everything(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    lines = []
    res = _by(run_chain(ctx, STEPS, log=lines.append))
    # A.txt and B.txt hold "1 2 3": sum 6, doubled 12, both sands 24
    assert res[("sum", "A")].data == {"total": 6.0}
    assert res[("double", "B")].data == {"value": 12.0}
    assert res[("all", STUDY)].data == {"grand": 24.0, "sands": ["A", "B"]}
    assert len(CALLS) == 5 and len(lines) == 5
    assert lines[0].startswith("[1/5] sum A: done")
    assert (tmp_path / "out/steps/double/A/double.txt").is_file()
    CALLS.clear()
    again = _by(run_chain(ctx, STEPS, log=None))
    assert CALLS == []
    assert {r.status for r in again.values()} == {"cached"}
    assert again[("all", STUDY)].data == res[("all", STUDY)].data
    run_doc = json.loads((tmp_path / "out/study_run.json").read_text())
    assert len(run_doc["tasks"]) == 5


def test_changed_input_reruns_only_what_depends_on_it(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    run_chain(ctx, STEPS, log=None)
    CALLS.clear()
    two_sand_study.sand("B").sieve_sheet.write_text("10 20\n")
    res = _by(run_chain(ctx, STEPS, log=None))
    assert sorted(CALLS) == [("all", STUDY), ("double", "B"), ("sum", "B")]
    assert res[("sum", "A")].status == "cached"
    # B: 10 + 20 = 30, doubled 60; A still 12: 72 in all
    assert res[("all", STUDY)].data["grand"] == 72.0


def test_failure_in_one_sand_is_isolated_and_not_cached(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    two_sand_study.sand("B").sieve_sheet.write_text("1 two 3\n")
    res = _by(run_chain(ctx, STEPS, log=None))
    assert res[("sum", "B")].status == "failed"
    assert "could not convert string to float: 'two'" in res[("sum", "B")].error
    assert res[("double", "B")].status == "skipped"
    assert res[("double", "B")].error == "needs sum, which failed"
    # the study-wide step still runs on the sand that completed: 12
    assert res[("all", STUDY)].data == {"grand": 12.0, "sands": ["A"]}
    assert (tmp_path / "out/logs/sum-B.log").read_text().startswith("Traceback")
    # fixing the sheet: the rerun does B and the study step, reuses A
    CALLS.clear()
    two_sand_study.sand("B").sieve_sheet.write_text("1 2 3\n")
    res = _by(run_chain(ctx, STEPS, log=None))
    assert sorted(CALLS) == [("all", STUDY), ("double", "B"), ("sum", "B")]
    assert res[("all", STUDY)].data["grand"] == 24.0


def test_interrupted_chain_resumes_where_it_stopped(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")

    INTERRUPT.add("B")
    with pytest.raises(KeyboardInterrupt):
        run_chain(ctx, STEPS, log=None)
    assert CALLS == [("sum", "A"), ("sum", "B"), ("double", "A")]
    CALLS.clear()
    INTERRUPT.clear()
    res = _by(run_chain(ctx, STEPS, log=None))
    assert CALLS == [("double", "B"), ("all", STUDY)]
    assert res[("double", "A")].status == "cached"


def test_corrupt_cache_record_is_recomputed(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    run_chain(ctx, STEPS, log=None)
    (tmp_path / "out/cache/sum/A.json").write_text('{"key": "trunc')
    CALLS.clear()
    res = _by(run_chain(ctx, STEPS, log=None))
    assert CALLS == [("sum", "A")]
    assert res[("sum", "A")].status == "done"
    # same result, same key: downstream stays cached
    assert res[("double", "A")].status == "cached"


def test_edited_step_code_is_rerun(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    run_chain(ctx, STEPS, log=None)

    def tripled(ctx, sand, upstream, workdir):
        return {"value": 3 * upstream["sum"]["total"]}

    steps = [STEPS[0], Step("double", "Double", tripled, _no_inputs, needs=("sum",)),
             STEPS[2]]
    res = _by(run_chain(ctx, steps, log=None))
    # same inputs, new code: recomputed (3 x 6 = 18 per sand), the sum reused
    assert res[("double", "A")].status == "done" and res[("double", "A")].data["value"] == 18
    assert res[("sum", "A")].status == "cached"


def test_step_that_needs_a_later_step_is_refused(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    with pytest.raises(ValueError, match="needs 'sum'"):
        run_chain(ctx, [STEPS[1], STEPS[0]], log=None)


def test_missing_data_is_not_given_and_skips_dependants(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")

    def only_a(ctx, sand):
        return {} if sand == "A" else None

    steps = [Step("sum", "Sum", _sum_run, only_a), STEPS[1]]
    res = _by(run_chain(ctx, steps, log=None))
    assert res[("sum", "B")].status == "not given"
    assert res[("double", "B")].error == "needs sum, which was not given"


def test_only_recomputes_the_named_step(two_sand_study, tmp_path):
    ctx = ChainContext(two_sand_study, tmp_path / "out")
    run_chain(ctx, STEPS, log=None)
    CALLS.clear()
    res = _by(run_chain(ctx, STEPS, log=None, only={"double"}))
    assert sorted(CALLS) == [("double", "A"), ("double", "B")]
    assert res[("sum", "A")].status == "cached" and res[("double", "A")].status == "done"
    # same result, same key: the study-wide step stays cached
    assert res[("all", STUDY)].status == "cached"
