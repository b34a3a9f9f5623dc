from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_mask_and_input_kept(perturb):
    import numpy as np
    from twolink_edu.grading import checks as c
    theta = np.arange(6, dtype=np.float32)
    mask = np.array([True, False, True, False, True, False])
    out = np.asarray(c.call(perturb, 'perturb', theta.copy(), mask, 0.5, np.random.default_rng(0)))
    c.close(out[~mask], theta[~mask], "the weights outside the mask (LayerNorm's: never perturbed)")
    assert not np.allclose(out[mask], theta[mask]), 'the weights inside the mask were not perturbed'
    assert out.dtype == theta.dtype, f'the result has dtype {out.dtype}, expected {theta.dtype}'

@test_case(points=None, hidden=False)
def test_theta_unchanged(perturb):
    import numpy as np
    from twolink_edu.grading import checks as c
    theta = np.ones(10)
    c.call(perturb, 'perturb', theta, np.ones(10, bool), 1.0, np.random.default_rng(1))
    c.close(theta, np.ones(10), 'theta after perturb (return a new array; do not change the input)')

@test_case(points=None, hidden=False)
def test_noise_scale(perturb):
    import numpy as np
    from twolink_edu.grading import checks as c
    theta = np.zeros(200000)
    noise = np.asarray(c.call(perturb, 'perturb', theta, np.ones(200000, bool), 0.03, np.random.default_rng(2)))
    c.close(noise.std(), 0.03, 'the std of the perturbation', rtol=0.02)
    c.close(noise.mean(), 0.0, 'the mean of the perturbation', atol=0.0005)

