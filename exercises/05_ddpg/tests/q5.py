from otter.test_files import test_case

OK_FORMAT = False

name = "q5"
points = 3

@test_case(points=None, hidden=False)
def test_start_and_floor(sigma_after):
    from twolink_edu.grading import checks as c
    c.close(c.call(sigma_after, 'sigma_after', 0), 2.0, 'sigma_after(0)')
    c.close(c.call(sigma_after, 'sigma_after', 10 ** 6), 0.1, 'sigma_after(10**6), on the floor')

@test_case(points=None, hidden=False)
def test_matches_the_book_noise(sigma_after):
    from twolink_edu.grading import checks as c
    from twolink_edu.noise import GaussianNoise
    noise = GaussianNoise(2.0, 0.1, 0.9999)
    done = 0
    for k in (1, 500, 5000, 29956, 29957, 40000):
        for _ in range(k - done):
            noise.decay_step()
        done = k
        c.close(c.call(sigma_after, 'sigma_after', k), noise.sigma, f'sigma_after({k})', rtol=1e-09)

@test_case(points=None, hidden=False)
def test_other_settings(sigma_after):
    from twolink_edu.grading import checks as c
    c.close(c.call(sigma_after, 'sigma_after', 3, sigma_start=1.0, sigma_end=0.0, decay=0.5), 0.125, 'sigma_after(3, 1, 0, 0.5)')

