from otter.test_files import test_case

OK_FORMAT = False

name = "q6"
points = 3

@test_case(points=None, hidden=False)
def test_symmetric_bounds(scale_action):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(scale_action, 'scale_action', np.array([0.5, -1.0]), np.array([-1.0, -1.0]), np.array([1.0, 1.0])), [0.5, -1.0], "scale_action onto [-1, 1] (the arm's own bounds)")

@test_case(points=None, hidden=False)
def test_asymmetric_bounds(scale_action):
    import numpy as np
    from twolink_edu.grading import checks as c
    low, high = (np.array([0.0, -3.0]), np.array([10.0, 1.0]))
    c.close(c.call(scale_action, 'scale_action', np.array([-1.0, 1.0]), low, high), [0.0, 1.0], 'the ends of [low, high]')
    c.close(c.call(scale_action, 'scale_action', np.array([0.0, 0.0]), low, high), [5.0, -1.0], 'the centre of [low, high]')

@test_case(points=None, hidden=False)
def test_batch_matches_the_book(scale_action):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.policies import ActionBounds
    rng = np.random.default_rng(14)
    low, high = (np.array([-2.0, 0.5]), np.array([2.0, 4.0]))
    u = rng.uniform(-1, 1, size=(6, 2))
    b = ActionBounds(low, high)
    c.close(c.call(scale_action, 'scale_action', u, low, high), b.centre + b.half * u, 'scale_action on a batch (6, 2)')

