from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_both_ways(adapt_sigma):
    from twolink_edu.grading import checks as c
    c.close(c.call(adapt_sigma, 'adapt_sigma', 0.1, 0.05, 0.2), 0.101, 'adapt_sigma(0.1, d=0.05, delta=0.2)')
    c.close(c.call(adapt_sigma, 'adapt_sigma', 0.1, 0.3, 0.2), 0.1 / 1.01, 'adapt_sigma(0.1, d=0.3, delta=0.2)')

@test_case(points=None, hidden=False)
def test_tie_and_alpha(adapt_sigma):
    from twolink_edu.grading import checks as c
    c.close(c.call(adapt_sigma, 'adapt_sigma', 0.2, 0.2, 0.2, alpha=2.0), 0.4, 'adapt_sigma at d = delta, alpha = 2')

@test_case(points=None, hidden=False)
def test_matches_the_book(adapt_sigma):
    from twolink_edu.grading import checks as c
    from twolink_edu.noise import AdaptiveParamNoise
    noise, sigma = (AdaptiveParamNoise(0.1, 1.01), 0.1)
    for d in [0.01, 0.5, 0.5, 0.02, 0.3, 0.0]:
        noise.adapt(d, 0.1)
        sigma = c.call(adapt_sigma, 'adapt_sigma', sigma, d, 0.1)
    c.close(sigma, noise.sigma, 'sigma after six adaptations')

