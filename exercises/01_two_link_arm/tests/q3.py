from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_reaches_the_point(elbow_down_ik):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import forward_kinematics
    for p in [(120.0, 40.0), (-60.0, -150.0), (10.0, 25.0), (0.0, 199.0)]:
        q = np.asarray(c.call(elbow_down_ik, 'elbow_down_ik', *p), dtype=float)
        c.close(q.shape, (2,), f'the shape of elbow_down_ik{p}')
        c.close(forward_kinematics(q)[1], p, f'the tip at the angles elbow_down_ik{p} gives', atol=1e-06)

@test_case(points=None, hidden=False)
def test_elbow_down_branch(elbow_down_ik):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import inverse_kinematics, wrap_angle
    for p in [(120.0, 40.0), (-60.0, -150.0)]:
        q = np.asarray(c.call(elbow_down_ik, 'elbow_down_ik', *p), dtype=float)
        assert q[1] >= 0, f'elbow_down_ik{p} gave q2 = {q[1]:.3f}; the elbow-down solution has q2 >= 0'
        c.close(wrap_angle(q), inverse_kinematics(np.array(p))[0], f'elbow_down_ik{p} (angles wrapped)')

@test_case(points=None, hidden=False)
def test_rim_and_out_of_reach(elbow_down_ik):
    from twolink_edu.grading import checks as c
    q = c.call(elbow_down_ik, 'elbow_down_ik', 200.0, 0.0)
    c.close(q, [0.0, 0.0], 'elbow_down_ik(200, 0), the stretched arm', atol=1e-06)
    c.raises(ValueError, elbow_down_ik, 'elbow_down_ik', 250.0, 0.0)
    c.raises(ValueError, elbow_down_ik, 'elbow_down_ik', 5.0, 5.0, l1=100.0, l2=60.0)

