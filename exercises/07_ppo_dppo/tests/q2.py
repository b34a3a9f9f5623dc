from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 2

@test_case(points=None, hidden=False)
def test_the_four_cases(gradient_flows):
    import numpy as np
    from twolink_edu.grading import checks as c
    logp = np.log(np.array([1.5, 1.5, 0.5, 0.5, 1.1, 0.9]))
    A = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    got = c.call(gradient_flows, 'gradient_flows', logp, np.zeros(6), A)
    c.close(got, [False, True, True, False, True, True], 'gradient_flows for r = 1.5, 1.5, 0.5, 0.5, 1.1, 0.9')

@test_case(points=None, hidden=False)
def test_matches_the_book_gradient(gradient_flows):
    import numpy as np
    from twolink_edu.algos.ppo import clipped_surrogate
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(20)
    logp, logp_old = (rng.normal(size=200) * 0.4, np.zeros(200))
    A = rng.choice([-1.0, 1.0], size=200) * rng.uniform(0.1, 2.0, size=200)
    _, dlogp = clipped_surrogate(logp, logp_old, A, 0.2)
    got = np.asarray(c.call(gradient_flows, 'gradient_flows', logp, logp_old, A), dtype=bool)
    c.close(got, dlogp != 0, "gradient_flows vs where the book's gradient is nonzero")

