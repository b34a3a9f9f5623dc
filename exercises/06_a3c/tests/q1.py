from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_no_episode_end(n_step_returns):
    import numpy as np
    from twolink_edu.grading import checks as c
    R = c.call(n_step_returns, 'n_step_returns', np.array([1.0, 1.0, 1.0]), np.zeros(3, bool), np.zeros(3, bool), np.array([0.0, 0.0, 10.0]), 0.5)
    c.close(R, [3.0, 4.0, 6.0], 'n_step_returns without an episode end (bootstrap from V(s_T) = 10)')

@test_case(points=None, hidden=False)
def test_termination_and_truncation(n_step_returns):
    import numpy as np
    from twolink_edu.grading import checks as c
    rew, v_next = (np.array([1.0, 2.0, 3.0, 4.0]), np.array([5.0, 6.0, 7.0, 8.0]))
    term = np.array([False, True, False, False])
    R = c.call(n_step_returns, 'n_step_returns', rew, term, term.copy(), v_next, 0.9)
    c.close(R, [1 + 0.9 * 2, 2.0, 3 + 0.9 * (4 + 0.9 * 8), 4 + 0.9 * 8], 'n_step_returns with a termination at t = 1')
    trunc = np.array([False, True, False, False])
    R = c.call(n_step_returns, 'n_step_returns', rew, np.zeros(4, bool), trunc, v_next, 0.9)
    c.close(R[:2], [1 + 0.9 * (2 + 0.9 * 6), 2 + 0.9 * 6], 'n_step_returns with a truncation at t = 1 (bootstraps from V)')

@test_case(points=None, hidden=False)
def test_matches_the_book(n_step_returns):
    import numpy as np
    from twolink_edu.algos.onpolicy import n_step_returns as ref
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(15)
    rew, v_next = (rng.normal(size=20), rng.normal(size=20))
    done = rng.random(20) < 0.2
    term = done & (rng.random(20) < 0.5)
    c.close(c.call(n_step_returns, 'n_step_returns', rew, term, done, v_next, 0.95), ref(rew, term, done, v_next, 0.95), 'n_step_returns on a random segment of 20 steps')

