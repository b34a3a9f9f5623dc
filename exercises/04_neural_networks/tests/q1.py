from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_against_the_book_layer(linear_backward):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.nn import Linear
    rng = np.random.default_rng(0)
    x, W, b, dy = (rng.normal(size=(5, 3)), rng.normal(size=(3, 4)), rng.normal(size=4), rng.normal(size=(5, 4)))
    layer = Linear(3, 4)
    layer.params = {'W': W, 'b': b}
    grads = {'W': np.zeros_like(W), 'b': np.zeros_like(b)}
    dx_ref = layer.backward(x, dy, grads)
    out = c.call(linear_backward, 'linear_backward', x, W, dy)
    assert len(out) == 3, 'linear_backward should return three arrays: (dx, dW, db)'
    c.close(out[0], dx_ref, 'dx')
    c.close(out[1], grads['W'], 'dW')
    c.close(out[2], grads['b'], 'db')

@test_case(points=None, hidden=False)
def test_finite_differences(linear_backward):
    import numpy as np
    from twolink_edu.gradcheck import numerical_gradient
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(1)
    x, W, b, w_out = (rng.normal(size=(2, 4)), rng.normal(size=(4, 3)), rng.normal(size=3), rng.normal(size=(2, 3)))
    loss = lambda x_, W_, b_: float(np.sum((x_ @ W_ + b_) * w_out))
    dx, dW, db = c.call(linear_backward, 'linear_backward', x, W, w_out)
    c.close(dx, numerical_gradient(lambda v: loss(v, W, b), x.copy()), 'dx vs finite differences', rtol=1e-05, atol=1e-06)
    c.close(dW, numerical_gradient(lambda v: loss(x, v, b), W.copy()), 'dW vs finite differences', rtol=1e-05, atol=1e-06)
    c.close(db, numerical_gradient(lambda v: loss(x, W, v), b.copy()), 'db vs finite differences', rtol=1e-05, atol=1e-06)

@test_case(points=None, hidden=False)
def test_batch_of_one(linear_backward):
    import numpy as np
    from twolink_edu.grading import checks as c
    x, W, dy = (np.array([[1.0, 2.0]]), np.array([[1.0, 0.0, 2.0], [0.0, 1.0, -1.0]]), np.array([[1.0, 1.0, 1.0]]))
    dx, dW, db = c.call(linear_backward, 'linear_backward', x, W, dy)
    c.close(dx, [[3.0, 0.0]], 'dx for one sample')
    c.close(dW, [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]], 'dW for one sample')
    c.close(db, [1.0, 1.0, 1.0], 'db for one sample (shape (n_out,))')

