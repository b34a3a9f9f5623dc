from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_simple_poses(arm_points):
    import numpy as np
    from twolink_edu.grading import checks as c
    elbow, tip = c.call(arm_points, 'arm_points', 0.0, 0.0, 0.0)
    c.close(tip, [200.0, 0.0, 0.0], 'the tip of arm_points(0, 0, 0), the arm stretched along x')
    c.close(elbow, [100.0, 0.0, 0.0], 'the elbow of arm_points(0, 0, 0)')
    tip = c.call(arm_points, 'arm_points', np.pi / 2, 0.0, 0.0)[1]
    c.close(tip, [0.0, 200.0, 0.0], 'the tip of arm_points(pi/2, 0, 0): the base turned a quarter', atol=1e-09)
    tip = c.call(arm_points, 'arm_points', 0.3, np.pi / 2, 0.0)[1]
    c.close(tip, [0.0, 0.0, 200.0], 'the tip of arm_points(0.3, pi/2, 0): straight up', atol=1e-09)

@test_case(points=None, hidden=False)
def test_against_the_dh_chain(arm_points):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import dh_chain
    from twolink_edu.kinematics3d import TABLE_3D
    for q in np.random.default_rng(2).uniform(-np.pi, np.pi, size=(5, 3)):
        frames = dh_chain(q, TABLE_3D)
        elbow, tip = c.call(arm_points, 'arm_points', *q)
        c.close(elbow, frames[2][:3, 3], f'the elbow of arm_points{tuple(np.round(q, 3).tolist())}', atol=1e-09)
        c.close(tip, frames[3][:3, 3], f'the tip of arm_points{tuple(np.round(q, 3).tolist())}', atol=1e-09)

