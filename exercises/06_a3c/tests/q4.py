from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 2

@test_case(points=None, hidden=False)
def test_values(log_prob_grad_mu):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(log_prob_grad_mu, 'log_prob_grad_mu', np.array([[1.0, -1.0]]), np.zeros((1, 2)), np.array([[0.5, 2.0]])), [[4.0, -0.25]], 'log_prob_grad_mu')

@test_case(points=None, hidden=False)
def test_finite_differences(log_prob_grad_mu):
    import numpy as np
    from twolink_edu.gradcheck import numerical_gradient
    from twolink_edu.grading import checks as c
    from twolink_edu.policies import gaussian_log_prob
    rng = np.random.default_rng(18)
    a, mu, std = (rng.normal(size=(3, 2)), rng.normal(size=(3, 2)), rng.uniform(0.3, 1.5, size=(3, 2)))
    want = numerical_gradient(lambda m: float(np.sum(gaussian_log_prob(a, m, std))), mu.copy())
    c.close(c.call(log_prob_grad_mu, 'log_prob_grad_mu', a, mu, std), want, 'vs finite differences', rtol=1e-05, atol=1e-07)

