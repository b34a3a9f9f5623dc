from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_planar_row(dh_transform):
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import dh_transform as ref
    T = c.call(dh_transform, 'dh_transform', 0.3, 0.0, 100.0, 0.0)
    c.close(T, ref(0.3, 0.0, 100.0, 0.0), 'dh_transform(0.3, 0, 100, 0)')

@test_case(points=None, hidden=False)
def test_twisted_rows(dh_transform):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import dh_transform as ref
    for args in [(-1.2, 0.0, 100.0, np.pi / 2), (2.5, 30.0, 50.0, -0.7), (0.0, 5.0, 0.0, np.pi)]:
        c.close(c.call(dh_transform, 'dh_transform', *args), ref(*args), f'dh_transform{args}')

@test_case(points=None, hidden=False)
def test_is_a_rigid_motion(dh_transform):
    import numpy as np
    from twolink_edu.grading import checks as c
    T = np.asarray(c.call(dh_transform, 'dh_transform', 0.8, 12.0, 40.0, 1.1), dtype=float)
    c.close(T.shape, (4, 4), 'the shape of the transform')
    c.close(T[3], [0.0, 0.0, 0.0, 1.0], 'the last row (homogeneous coordinates)')
    R = T[:3, :3]
    c.close(R.T @ R, np.eye(3), 'R^T R of the rotation part (a rotation is orthonormal)')

