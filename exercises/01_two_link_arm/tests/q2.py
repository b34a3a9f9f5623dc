from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_straight_and_folded(tip_position):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(tip_position, 'tip_position', 0.0, 0.0), [200.0, 0.0], 'tip_position(0, 0), the stretched arm')
    c.close(c.call(tip_position, 'tip_position', 0.0, np.pi), [0.0, 0.0], 'tip_position(0, pi), folded back', atol=1e-09)
    c.close(c.call(tip_position, 'tip_position', np.pi / 2, 0.0), [0.0, 200.0], 'tip_position(pi/2, 0)', atol=1e-09)

@test_case(points=None, hidden=False)
def test_q2_is_relative(tip_position):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import forward_kinematics
    rng = np.random.default_rng(1)
    for q1, q2 in rng.uniform(-np.pi, np.pi, size=(5, 2)):
        c.close(c.call(tip_position, 'tip_position', q1, q2), forward_kinematics(np.array([q1, q2]))[1], f'tip_position({q1:.3f}, {q2:.3f})')

@test_case(points=None, hidden=False)
def test_link_lengths(tip_position):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(tip_position, 'tip_position', 0.0, np.pi / 2, l1=50.0, l2=30.0), [50.0, 30.0], 'tip_position(0, pi/2, l1=50, l2=30)')

