from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 4

@test_case(points=None, hidden=False)
def test_each_solution_reaches_the_point(ik_solutions):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics3d import forward_kinematics_3d
    for p in [(100.0, 60.0, 40.0), (-50.0, 120.0, -90.0), (30.0, -20.0, 150.0)]:
        q = np.asarray(c.call(ik_solutions, 'ik_solutions', *p), dtype=float)
        c.close(q.shape, (4, 3), f'the shape of ik_solutions{p}')
        for k in range(4):
            c.close(forward_kinematics_3d(q[k])[1], p, f'the tip at solution {k} of ik_solutions{p}', atol=1e-06)

@test_case(points=None, hidden=False)
def test_the_branches_are_in_order(ik_solutions):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.kinematics import wrap_angle
    from twolink_edu.kinematics3d import BRANCHES, inverse_kinematics_3d
    p = (100.0, 60.0, 40.0)
    got = wrap_angle(np.asarray(c.call(ik_solutions, 'ik_solutions', *p), dtype=float))
    for k, branch in enumerate(BRANCHES):
        c.close(got[k], wrap_angle(inverse_kinematics_3d(np.array(p))[k]), f'solution {k} ({branch}) of ik_solutions{p}')

@test_case(points=None, hidden=False)
def test_out_of_reach(ik_solutions):
    from twolink_edu.grading import checks as c
    c.raises(ValueError, ik_solutions, 'ik_solutions', 150.0, 150.0, 50.0)
    c.raises(ValueError, ik_solutions, 'ik_solutions', 5.0, 0.0, 5.0, l2=100.0, l3=60.0)

