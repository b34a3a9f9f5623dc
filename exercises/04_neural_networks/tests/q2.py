from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_values(tanh_backward):
    import numpy as np
    from twolink_edu.grading import checks as c
    z = np.array([[-2.0, 0.0, 0.5]])
    c.close(c.call(tanh_backward, 'tanh_backward', np.tanh(z), np.ones_like(z)), 1.0 - np.tanh(z) ** 2, 'tanh_backward')

@test_case(points=None, hidden=False)
def test_saturation(tanh_backward):
    import numpy as np
    from twolink_edu.grading import checks as c
    y = np.tanh(np.array([30.0, -30.0]))
    c.close(c.call(tanh_backward, 'tanh_backward', y, np.array([5.0, 5.0])), [0.0, 0.0], 'tanh_backward where tanh saturates', atol=1e-12)

@test_case(points=None, hidden=False)
def test_finite_differences(tanh_backward):
    import numpy as np
    from twolink_edu.gradcheck import numerical_gradient
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(2)
    z, w = (rng.normal(size=(3, 4)), rng.normal(size=(3, 4)))
    want = numerical_gradient(lambda v: float(np.sum(np.tanh(v) * w)), z.copy())
    c.close(c.call(tanh_backward, 'tanh_backward', np.tanh(z), w), want, 'dz vs finite differences', rtol=1e-05, atol=1e-07)

