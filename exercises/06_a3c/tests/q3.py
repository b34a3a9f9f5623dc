from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_unit_gaussian(gaussian_entropy):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(gaussian_entropy, 'gaussian_entropy', np.ones((1, 2))), [1.0 + np.log(2 * np.pi)], 'entropy of N(0, I_2)')

@test_case(points=None, hidden=False)
def test_matches_the_book(gaussian_entropy):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.policies import gaussian_entropy as ref
    std = np.random.default_rng(17).uniform(0.05, 3.0, size=(4, 3))
    c.close(c.call(gaussian_entropy, 'gaussian_entropy', std), ref(std), 'gaussian_entropy on (4, 3)')

@test_case(points=None, hidden=False)
def test_narrow_is_negative(gaussian_entropy):
    import numpy as np
    from twolink_edu.grading import checks as c
    h = np.asarray(c.call(gaussian_entropy, 'gaussian_entropy', np.full((1, 1), 0.01)), dtype=float)
    assert h.shape == (1,) and h[0] < 0, f'a narrow Gaussian (std 0.01) has negative differential entropy, got {h}'

