from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_relative(joint_angles):
    from twolink_edu.grading import checks as c
    c.close(c.call(joint_angles, 'joint_angles', 0.5, 1.25), [0.5, 0.75], 'joint_angles(0.5, 1.25)')

@test_case(points=None, hidden=False)
def test_wrapping(joint_angles):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(joint_angles, 'joint_angles', 3.0, -3.0), [3.0, 2 * np.pi - 6.0], 'joint_angles(3, -3)')
    c.close(c.call(joint_angles, 'joint_angles', 7.0, 7.0), [7.0 - 2 * np.pi, 0.0], 'joint_angles(7, 7)')

@test_case(points=None, hidden=False)
def test_half_open_interval(joint_angles):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(joint_angles, 'joint_angles', np.pi, 0.0), [-np.pi, -np.pi], 'joint_angles(pi, 0)')

