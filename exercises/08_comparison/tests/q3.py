from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_constant_values(bootstrap_ci):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(bootstrap_ci, 'bootstrap_ci', np.full(5, 3.0)), [3.0, 3.0, 3.0], 'bootstrap_ci of five equal values')

@test_case(points=None, hidden=False)
def test_nans_are_dropped(bootstrap_ci):
    import numpy as np
    from twolink_edu.grading import checks as c
    out = np.asarray(c.call(bootstrap_ci, 'bootstrap_ci', np.array([1.0, np.nan, 3.0, 2.0])), dtype=float)
    c.close(out[0], 2.0, 'the mean of (1, nan, 3, 2) with the NaN dropped')
    assert out[1] <= out[0] <= out[2] and 1.0 <= out[1] and (out[2] <= 3.0), f'the interval should hold the mean, got {out}'

@test_case(points=None, hidden=False)
def test_width_for_a_large_sample(bootstrap_ci):
    import numpy as np
    from twolink_edu.grading import checks as c
    x = np.random.default_rng(24).normal(size=400)
    mean, lo, hi = c.call(bootstrap_ci, 'bootstrap_ci', x)
    c.close(hi - lo, 2 * 1.96 * x.std() / np.sqrt(400), "the interval's width for 400 normal values", rtol=0.15)

