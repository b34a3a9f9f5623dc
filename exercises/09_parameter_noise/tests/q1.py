from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_shift(policy_distance):
    import numpy as np
    from twolink_edu.grading import checks as c
    u = np.random.default_rng(25).uniform(-1, 1, size=(32, 2))
    c.close(c.call(policy_distance, 'policy_distance', u, u + 0.1), 0.1, 'policy_distance(u, u + 0.1)')
    c.close(c.call(policy_distance, 'policy_distance', u, u), 0.0, 'policy_distance(u, u)')

@test_case(points=None, hidden=False)
def test_opposite_differences_do_not_cancel(policy_distance):
    import numpy as np
    from twolink_edu.grading import checks as c
    u = np.zeros((2, 1))
    c.close(c.call(policy_distance, 'policy_distance', u, np.array([[0.5], [-0.5]])), 0.5, 'policy_distance with differences +0.5 and -0.5 (the square goes inside the mean)')

@test_case(points=None, hidden=False)
def test_matches_the_book(policy_distance):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.noise import policy_distance as ref
    rng = np.random.default_rng(26)
    u, v = (rng.normal(size=(128, 2)), rng.normal(size=(128, 2)))
    c.close(c.call(policy_distance, 'policy_distance', u, v), ref(u, v), 'policy_distance on a batch of 128')

