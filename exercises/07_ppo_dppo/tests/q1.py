from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_ratio_one(clipped_objective):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(clipped_objective, 'clipped_objective', np.zeros(3), np.zeros(3), np.array([2.0, -1.0, 0.5])), [2.0, -1.0, 0.5], 'the objective at r = 1 (the old policy): just A')

@test_case(points=None, hidden=False)
def test_clipping_by_sign_of_A(clipped_objective):
    import numpy as np
    from twolink_edu.grading import checks as c
    logp_old = np.zeros(4)
    logp = np.log(np.array([1.5, 1.5, 0.5, 0.5]))
    A = np.array([1.0, -1.0, 1.0, -1.0])
    c.close(c.call(clipped_objective, 'clipped_objective', logp, logp_old, A), [1.2, -1.5, 0.5, -0.8], 'the objective at r = 1.5, 1.5, 0.5, 0.5 with A = +1, -1, +1, -1')

@test_case(points=None, hidden=False)
def test_matches_the_book(clipped_objective):
    import numpy as np
    from twolink_edu.algos.ppo import clipped_surrogate
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(19)
    logp, logp_old, A = (rng.normal(size=50) * 0.3, rng.normal(size=50) * 0.3, rng.normal(size=50))
    loss, _ = clipped_surrogate(logp, logp_old, A, 0.1)
    got = np.asarray(c.call(clipped_objective, 'clipped_objective', logp, logp_old, A, eps=0.1), dtype=float)
    c.close(got.shape, (50,), 'the shape of the objective (one value per sample)')
    c.close(-got.mean(), loss, "minus the mean objective vs the book's PPO loss")

