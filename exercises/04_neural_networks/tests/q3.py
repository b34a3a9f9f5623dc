from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_against_the_book_layer(layernorm_forward):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.nn import LayerNorm
    rng = np.random.default_rng(3)
    x, gain, bias = (rng.normal(3.0, 2.0, size=(4, 6)), rng.normal(size=6), rng.normal(size=6))
    layer = LayerNorm(6)
    layer.params = {'gain': gain, 'bias': bias}
    c.close(c.call(layernorm_forward, 'layernorm_forward', x, gain, bias), layer.forward(x)[0], 'layernorm_forward')

@test_case(points=None, hidden=False)
def test_rows_are_normalised(layernorm_forward):
    import numpy as np
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(4)
    y = np.asarray(c.call(layernorm_forward, 'layernorm_forward', rng.normal(size=(3, 50)) * 7 + 2, np.ones(50), np.zeros(50)))
    c.close(y.mean(axis=1), np.zeros(3), 'the row means (normalise over axis -1, not the batch)', atol=1e-09)
    c.close(y.std(axis=1), np.ones(3), 'the row standard deviations', rtol=0.0001)

@test_case(points=None, hidden=False)
def test_constant_row(layernorm_forward):
    import numpy as np
    from twolink_edu.grading import checks as c
    y = c.call(layernorm_forward, 'layernorm_forward', np.full((1, 4), 3.0), np.ones(4), np.full(4, 0.5))
    c.close(y, np.full((1, 4), 0.5), 'layernorm_forward of a constant row (eps keeps it finite)')

