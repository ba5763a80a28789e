"""The closed-loop benchmark's table: wall-clock and CPU-time rates, the target verdicts, the load it ran under."""

from lad.evaluate.bench import format_triad_report


def _run(batch, threads, wall, cpu, loads):
    return {"batch": batch, "threads": threads, "ticks_per_second": wall[1], "ticks_per_second_runs": wall,
            "real_time_factor": wall[1] * 0.1, "ticks_per_cpu_second": cpu[1], "ticks_per_cpu_second_runs": cpu,
            "load_average": loads}


def test_the_triad_table_gives_cpu_time_rates_verdicts_and_the_load():
    result = {"single": _run(1, 1, [2000.0, 2500.0, 2600.0], [3000.0, 3100.0, 3300.0], [0.5, 0.7]),
              "batch": _run(64, 2, [7000.0, 7500.0, 7700.0], [4000.0, 4100.0, 4200.0], [1.9]),
              "targets": {"single_ticks_per_second": 5000, "batch_speedup": 1.6}}
    rows = {(measure, unit): (value, target, verdict) for measure, unit, value, target, verdict
            in format_triad_report(result)}
    assert rows[("triad, B=1, 1 core", "ticks/s")] == ("2,500 (2,000–2,600)", "≥ 5,000", "MISSED")
    assert rows[("triad, B=1, 1 core, per CPU second", "ticks/s")][0] == "3,100 (3,000–3,300)"
    assert rows[("triad, B=64 ÷ B=1", "ratio")][0] == "3.00×" and rows[("triad, B=64 ÷ B=1", "ratio")][2] == "met"
    assert rows[("load average (1 min) while measured", "")][0] == "0.5–1.9"


def test_results_recorded_before_cpu_times_still_make_a_table():
    old = {key: value for key, value in _run(1, 1, [1.0, 2.0, 3.0], [1.0, 2.0, 3.0], []).items()
           if not key.startswith("ticks_per_cpu") and key != "load_average"}
    result = {"single": old, "batch": old, "targets": {"single_ticks_per_second": 5000, "batch_speedup": 1.6}}
    assert len(format_triad_report(result)) == 4


def test_measure_triad_times_the_laps_it_reports():
    from lad.evaluate.bench import measure_triad

    result = measure_triad(batch=2, threads=1, lap_time=1.0, repeats=2)
    assert result["batch"] == 2 and result["threads"] == 1
    assert len(result["ticks_per_second_runs"]) == 2 and len(result["ticks_per_cpu_second_runs"]) == 2
    assert result["ticks_per_second_runs"] == sorted(result["ticks_per_second_runs"])
    assert all(rate > 0 for rate in result["ticks_per_second_runs"] + result["ticks_per_cpu_second_runs"])
    assert result["ticks_per_second"] in result["ticks_per_second_runs"]
    assert result["real_time_factor"] == result["ticks_per_second"] * 0.1


def test_bench_triad_refuses_a_non_positive_repeat_count():
    import pytest

    from lad.core.errors import InputError
    from lad.evaluate.bench import bench_triad

    with pytest.raises(InputError, match="repeats"):
        bench_triad(repeats=0)


def test_the_triad_table_compares_a_course_with_the_test_course():
    single = _run(1, 1, [2000.0, 2500.0, 2600.0], [3000.0, 3100.0, 3300.0], [0.5])
    course = _run(1, 1, [900.0, 1000.0, 1100.0], [1400.0, 1600.0, 1700.0], [0.5]) | {
        "course": "slam-building", "segments": 147770, "ratio_runs": [0.36, 0.4, 0.5], "ratio": 0.4}
    result = {"single": single, "batch": _run(64, 2, [7000.0] * 3, [4000.0] * 3, [0.6]), "course": course,
              "targets": {"single_ticks_per_second": 5000, "batch_speedup": 1.6, "course_share_of_test": 0.5}}
    rows = {(measure, unit): (value, target, verdict) for measure, unit, value, target, verdict
            in format_triad_report(result)}
    assert rows[("triad on slam-building (147,770 segments), B=1, 1 core", "ticks/s")][0] == "1,000 (900–1,100)"
    assert rows[("triad on slam-building ÷ on test, run by run", "ratio")] == ("0.40 (0.36–0.50)", "≥ 0.50", "MISSED")
    assert rows[("triad on slam-building ÷ on test, per CPU second (medians)", "ratio")] == ("0.52", "≥ 0.50", "met")
