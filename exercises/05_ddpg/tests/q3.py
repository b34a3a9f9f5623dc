from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_values(critic_loss_grad):
    import numpy as np
    from twolink_edu.grading import checks as c
    L, g = c.call(critic_loss_grad, 'critic_loss_grad', np.array([1.0, 2.0]), np.array([0.0, 4.0]))
    c.close(L, 2.5, 'L for y = (1, 2), q = (0, 4)')
    c.close(g, [-1.0, 2.0], 'dL/dq for y = (1, 2), q = (0, 4)')

@test_case(points=None, hidden=False)
def test_finite_differences(critic_loss_grad):
    import numpy as np
    from twolink_edu.gradcheck import numerical_gradient
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(11)
    y, q = (rng.normal(size=8), rng.normal(size=8))
    want = numerical_gradient(lambda v: float(np.mean((y - v) ** 2)), q.copy())
    c.close(c.call(critic_loss_grad, 'critic_loss_grad', y, q)[1], want, 'dL/dq vs finite differences', rtol=1e-05, atol=1e-08)

@test_case(points=None, hidden=False)
def test_perfect_fit(critic_loss_grad):
    import numpy as np
    from twolink_edu.grading import checks as c
    L, g = c.call(critic_loss_grad, 'critic_loss_grad', np.array([3.0]), np.array([3.0]))
    c.close(L, 0.0, 'L when q = y')
    c.close(g, [0.0], 'dL/dq when q = y (shape (1,))')

