from otter.test_files import test_case

OK_FORMAT = False

name = "q5"
points = 3

@test_case(points=None, hidden=False)
def test_first_step_is_lr_times_sign(adam_step):
    import numpy as np
    from twolink_edu.grading import checks as c
    theta, g = (np.zeros(3), np.array([0.0001, -50.0, 3.0]))
    new_theta, m, v = c.call(adam_step, 'adam_step', theta, g, np.zeros(3), np.zeros(3), 1, lr=0.01)
    c.close(new_theta, -0.01 * np.sign(g), 'theta after the first step (bias correction at t = 1)', rtol=0.001)
    c.close(m, 0.1 * g, 'm after the first step')
    c.close(v, 0.001 * g * g, 'v after the first step')

@test_case(points=None, hidden=False)
def test_matches_the_book_optimiser(adam_step):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.optim import Adam
    rng = np.random.default_rng(8)
    theta, ref_theta = (rng.normal(size=5), None)
    ref_theta = theta.copy()
    opt = Adam(5, lr=0.05, betas=(0.8, 0.99), eps=1e-06)
    m, v = (np.zeros(5), np.zeros(5))
    for t in range(1, 6):
        g = rng.normal(size=5)
        opt.step(ref_theta, g)
        theta, m, v = c.call(adam_step, 'adam_step', theta, g, m, v, t, lr=0.05, beta1=0.8, beta2=0.99, eps=1e-06)
        c.close(theta, ref_theta, f'theta after step {t}')

@test_case(points=None, hidden=False)
def test_zero_gradient_keeps_moving_with_momentum(adam_step):
    import numpy as np
    from twolink_edu.grading import checks as c
    theta, m, v = c.call(adam_step, 'adam_step', np.ones(2), np.zeros(2), np.array([0.5, -0.5]), np.array([0.25, 0.25]), 10)
    assert np.all(np.asarray(theta)[0] < 1.0) and np.asarray(theta)[1] > 1.0, f'with g = 0 the momentum m should still move theta, got {theta}'
    c.close(m, [0.45, -0.45], 'm decays by beta1 when g = 0')

