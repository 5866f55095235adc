import json

from sim.bench import run_sim_benchmark


def test_benchmark_returns_one_json_ready_record():
    out = run_sim_benchmark(seconds=1.0, seed=0)
    json.dumps(out)
    for key in ("real_time_factor", "sim_time_s", "wall_time_s", "time_step_s"):
        assert out[key] > 0
    assert out["sim_time_s"] == out["steps"] * out["time_step_s"]
    assert out["rigid_collisions"] == 0
    # stepping is part of the loop: its ceiling can only be above the loop's own factor
    assert 0 < out["physics_wall_time_s"] < out["wall_time_s"]
    assert out["physics_ceiling_rtf"] > out["real_time_factor"]
