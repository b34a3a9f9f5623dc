from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 3

@test_case(points=None, hidden=False)
def test_stretched_out_level(base_inertia):
    from twolink_edu.grading import checks as c
    P, A = ((100 ** 2 + 25) / 12, 25 / 6)
    want = 50 ** 2 + 150 ** 2 + 2 * P
    c.close(c.call(base_inertia, 'base_inertia', 0.0, 0.0), want, 'base_inertia(0, 0), the arm out level')
    raised = c.call(base_inertia, 'base_inertia', 1.5707963267948966, 0.0)
    c.close(raised, 2 * A, "base_inertia(pi/2, 0), the arm straight up: only the bars' own spin", rtol=1e-06, atol=1e-06)

@test_case(points=None, hidden=False)
def test_against_mujoco(base_inertia):
    import mujoco
    import numpy as np
    from twolink_edu.envs.physics3d import Reach3DPhysicsEnv
    from twolink_edu.grading import checks as c
    env = Reach3DPhysicsEnv()
    env.reset(seed=0)
    for q in np.random.default_rng(4).uniform(-np.pi, np.pi, size=(4, 3)):
        env.data.qpos[:] = q
        mujoco.mj_forward(env.model, env.data)
        full = np.zeros((3, 3))
        mujoco.mj_fullM(env.model, env.data, full)
        got = c.call(base_inertia, 'base_inertia', q[1], q[2])
        c.close(got, full[0, 0], f"base_inertia({q[1]:.3f}, {q[2]:.3f}) against MuJoCo's mass matrix")

