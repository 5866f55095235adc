import dataclasses

import numpy as np

from sim.noise import NoiseModel, UniformStream


def test_uniform_stream_reproduces_single_draws_bit_for_bit():
    single = np.random.default_rng(5)
    stream = UniformStream(np.random.default_rng(5), block=17)  # refills mid-draw
    choice = np.random.default_rng(0)
    for _ in range(2000):
        if choice.random() < 0.3:
            assert stream.random() == single.random()
        else:
            assert stream.symmetric(9) == single.uniform(-1.0, 1.0, 9).tolist()


def test_paper15_is_the_paper_noise_at_the_trackers_rate():
    p15 = NoiseModel.from_name("paper15")
    assert p15.sample_rate == 15.0
    assert dataclasses.replace(p15, sample_rate=None) == NoiseModel.paper()
