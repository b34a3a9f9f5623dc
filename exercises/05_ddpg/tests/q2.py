from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_ends(soft_update):
    import numpy as np
    from twolink_edu.grading import checks as c
    a, b = (np.array([1.0, 2.0]), np.array([3.0, -4.0]))
    c.close(c.call(soft_update, 'soft_update', a.copy(), b.copy(), 0.0), a, 'soft_update with tau = 0 (the target stays)')
    c.close(c.call(soft_update, 'soft_update', a.copy(), b.copy(), 1.0), b, 'soft_update with tau = 1 (a hard copy)')

@test_case(points=None, hidden=False)
def test_matches_eq6(soft_update):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.nn import soft_update as ref
    rng = np.random.default_rng(10)
    target, theta = (rng.normal(size=6), rng.normal(size=6))
    want = target.copy()
    ref(want, theta, 0.01)
    got = c.call(soft_update, 'soft_update', target.copy(), theta.copy(), 0.01)
    c.close(got, want, 'soft_update with tau = 0.01')

@test_case(points=None, hidden=False)
def test_forgets_geometrically(soft_update):
    import numpy as np
    from twolink_edu.grading import checks as c
    target, theta = (np.array([1.0]), np.array([0.0]))
    theta_before = theta.copy()
    for _ in range(100):
        target = c.call(soft_update, 'soft_update', target, theta, 0.01)
    c.close(theta, theta_before, 'theta (soft_update must not change the learned parameters)')
    c.close(target, [0.99 ** 100], 'the target after 100 updates towards 0')

