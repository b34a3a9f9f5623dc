from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 3

@test_case(points=None, hidden=False)
def test_against_the_book_layer(layernorm_backward):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.nn import LayerNorm
    rng = np.random.default_rng(5)
    x, gain, bias, dy = (rng.normal(size=(4, 5)), rng.normal(size=5), rng.normal(size=5), rng.normal(size=(4, 5)))
    layer = LayerNorm(5)
    layer.params = {'gain': gain, 'bias': bias}
    _, saved = layer.forward(x)
    grads = {'gain': np.zeros(5), 'bias': np.zeros(5)}
    dx = layer.backward(saved, dy, grads)
    out = c.call(layernorm_backward, 'layernorm_backward', x, gain, dy)
    assert len(out) == 3, 'layernorm_backward should return three arrays: (dx, dgain, dbias)'
    c.close(out[0], dx, 'dx')
    c.close(out[1], grads['gain'], 'dgain')
    c.close(out[2], grads['bias'], 'dbias')

@test_case(points=None, hidden=False)
def test_finite_differences(layernorm_backward):
    import numpy as np
    from twolink_edu.gradcheck import numerical_gradient
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(6)
    x, gain, w = (rng.normal(size=(3, 7)), rng.normal(size=7), rng.normal(size=(3, 7)))

    def loss(v):
        mu, var = (v.mean(axis=-1, keepdims=True), v.var(axis=-1, keepdims=True))
        return float(np.sum(gain * (v - mu) / np.sqrt(var + 1e-05) * w))
    dx = c.call(layernorm_backward, 'layernorm_backward', x, gain, w)[0]
    c.close(dx, numerical_gradient(loss, x.copy()), 'dx vs finite differences', rtol=0.0001, atol=1e-06)

@test_case(points=None, hidden=False)
def test_shift_invariance(layernorm_backward):
    import numpy as np
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(7)
    dx = np.asarray(c.call(layernorm_backward, 'layernorm_backward', rng.normal(size=(2, 6)), np.ones(6), rng.normal(size=(2, 6)))[0])
    c.close(dx.sum(axis=1), np.zeros(2), 'the row sums of dx (adding a constant to a row changes nothing)', atol=1e-09)

