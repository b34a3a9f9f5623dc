from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_against_finite_differences(jacobian):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics3d import forward_kinematics_3d
    h = 1e-06
    for q in np.random.default_rng(3).uniform(-np.pi, np.pi, size=(4, 3)):
        numeric = np.stack([(forward_kinematics_3d(q + h * e)[1] - forward_kinematics_3d(q - h * e)[1]) / (2 * h) for e in np.eye(3)], axis=1)
        got = np.asarray(c.call(jacobian, 'jacobian', *q), dtype=float)
        c.close(got, numeric, f'jacobian{tuple(np.round(q, 3).tolist())} against central differences', rtol=1e-05, atol=1e-05)

@test_case(points=None, hidden=False)
def test_the_determinant(jacobian):
    import numpy as np
    from twolink_edu.grading import checks as c
    q = (0.4, 0.7, -1.1)
    R = 100 * np.cos(0.7) + 100 * np.cos(0.7 - 1.1)
    got = np.linalg.det(np.asarray(c.call(jacobian, 'jacobian', *q), dtype=float))
    c.close(got, -100 * 100 * np.sin(-1.1) * R, 'det jacobian(0.4, 0.7, -1.1), against -l2 l3 sin(q3) R')
    stretched = np.linalg.det(np.asarray(c.call(jacobian, 'jacobian', 0.2, 0.3, 0.0), dtype=float))
    c.close(stretched, 0.0, 'det jacobian(0.2, 0.3, 0): the stretched arm is singular', atol=1e-06)

