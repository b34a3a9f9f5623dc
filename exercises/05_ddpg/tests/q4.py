from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 3

@test_case(points=None, hidden=False)
def test_one_sample_one_action(actor_gradient):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(actor_gradient, 'actor_gradient', np.array([[2.0]]), np.array([[[1.0, -1.0, 0.5]]])), [2.0, -2.0, 1.0], 'actor_gradient for N = 1, k = 1')

@test_case(points=None, hidden=False)
def test_batch_mean_and_action_sum(actor_gradient):
    import numpy as np
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(12)
    dq, J = (rng.normal(size=(4, 2)), rng.normal(size=(4, 2, 5)))
    want = sum((dq[i, j] * J[i, j] for i in range(4) for j in range(2))) / 4
    c.close(c.call(actor_gradient, 'actor_gradient', dq, J), want, 'actor_gradient for N = 4, k = 2, P = 5')

@test_case(points=None, hidden=False)
def test_against_backprop(actor_gradient):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.nn import MLP
    rng = np.random.default_rng(13)
    net = MLP([3, 4, 2], rng, output_activation='tanh')
    s, dq = (rng.normal(size=(2, 3)), rng.normal(size=(2, 2)))
    _, tape = net.forward(s, keep=True)
    _, want = net.backward(tape, dq / 2)
    J = np.zeros((2, 2, net.theta.size))
    for i in range(2):
        for j in range(2):
            e = np.zeros((2, 2))
            e[i, j] = 1.0
            J[i, j] = net.backward(tape, e)[1]
    c.close(c.call(actor_gradient, 'actor_gradient', dq, J), want, 'actor_gradient vs backpropagation')

