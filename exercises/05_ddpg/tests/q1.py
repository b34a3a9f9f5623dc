from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_values(bellman_target):
    import numpy as np
    from twolink_edu.grading import checks as c
    y = c.call(bellman_target, 'bellman_target', np.array([1.0, -0.5]), np.array([False, False]), np.array([10.0, 2.0]))
    c.close(y, [10.0, 1.3], "bellman_target with gamma = 0.9, the paper's")

@test_case(points=None, hidden=False)
def test_termination_stops_the_bootstrap(bellman_target):
    import numpy as np
    from twolink_edu.grading import checks as c
    y = c.call(bellman_target, 'bellman_target', np.array([11.0, 0.2]), np.array([True, False]), np.array([50.0, 50.0]), gamma=0.9)
    c.close(y, [11.0, 45.2], 'bellman_target where the first transition terminated')

@test_case(points=None, hidden=False)
def test_shape_is_kept(bellman_target):
    import numpy as np
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(9)
    r, q_next, term = (rng.normal(size=16), rng.normal(size=16), rng.random(16) < 0.3)
    c.close(c.call(bellman_target, 'bellman_target', r, term, q_next), r + 0.9 * ~term * q_next, 'bellman_target on a batch of 16')

