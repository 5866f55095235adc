from planners.bench import bench_planning


def test_bench_planning_reports_the_median():
    out = bench_planning(queries=2, planner="rrtconnect", time_budget=0.5)
    assert out["found"] == 2
    assert 0.0 < out["planning_time_p50_s"] <= out["planning_time_max_s"]
