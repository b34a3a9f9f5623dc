from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_standard_normal(gaussian_log_prob):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(gaussian_log_prob, 'gaussian_log_prob', np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))), [-0.5 * np.log(2 * np.pi)], 'log pi at the mean of N(0, 1)')

@test_case(points=None, hidden=False)
def test_matches_the_book(gaussian_log_prob):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.policies import gaussian_log_prob as ref
    rng = np.random.default_rng(16)
    a, mu, std = (rng.normal(size=(5, 2)), rng.normal(size=(5, 2)), rng.uniform(0.1, 2.0, size=(5, 2)))
    c.close(c.call(gaussian_log_prob, 'gaussian_log_prob', a, mu, std), ref(a, mu, std), 'gaussian_log_prob, N = 5, k = 2')

@test_case(points=None, hidden=False)
def test_integrates_to_one(gaussian_log_prob):
    import numpy as np
    from twolink_edu.grading import checks as c
    x = np.linspace(-8, 8, 4001)[:, None]
    p = np.exp(np.asarray(c.call(gaussian_log_prob, 'gaussian_log_prob', x, np.full_like(x, 1.0), np.full_like(x, 0.7)), dtype=float))
    c.close(np.sum(p) * (x[1, 0] - x[0, 0]), 1.0, 'the integral of pi over a (a density integrates to 1)', rtol=0.0001)

