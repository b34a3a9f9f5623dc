from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_lambda_zero_is_td_error(gae):
    import numpy as np
    from twolink_edu.grading import checks as c
    rew, v, v_next = (np.array([1.0, 0.0, 2.0]), np.array([0.5, 1.0, 1.5]), np.array([1.0, 1.5, 3.0]))
    no = np.zeros(3, bool)
    c.close(c.call(gae, 'gae', rew, no, no, v, v_next, 0.9, 0.0), rew + 0.9 * v_next - v, 'gae with lam = 0')

@test_case(points=None, hidden=False)
def test_lambda_one_is_monte_carlo(gae):
    import numpy as np
    from twolink_edu.algos.onpolicy import n_step_returns
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(21)
    rew, v, v_next = (rng.normal(size=12), rng.normal(size=12), rng.normal(size=12))
    v_next[:-1] = v[1:]
    done = np.zeros(12, bool)
    want = n_step_returns(rew, done, done, v_next, 0.95) - v
    c.close(c.call(gae, 'gae', rew, done, done, v, v_next, 0.95, 1.0), want, 'gae with lam = 1 vs R_t - V(s_t)')

@test_case(points=None, hidden=False)
def test_episode_ends(gae):
    import numpy as np
    from twolink_edu.algos.onpolicy import gae as ref
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(22)
    rew, v, v_next = (rng.normal(size=30), rng.normal(size=30), rng.normal(size=30))
    done = rng.random(30) < 0.2
    term = done & (rng.random(30) < 0.5)
    c.close(c.call(gae, 'gae', rew, term, done, v, v_next, 0.99, 0.95), ref(rew, term, done, v, v_next, 0.99, 0.95), 'gae over a segment with terminations and truncations')

