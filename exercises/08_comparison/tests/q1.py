from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_by_hand(moving_mean):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(moving_mean, 'moving_mean', np.array([1.0, 2.0, 3.0, 4.0, 5.0]), window=3), [1.0, 1.5, 2.0, 3.0, 4.0], 'moving_mean([1, 2, 3, 4, 5], window=3)')

@test_case(points=None, hidden=False)
def test_window_longer_than_x(moving_mean):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(moving_mean, 'moving_mean', np.array([4.0, 0.0]), window=100), [4.0, 2.0], 'moving_mean of 2 values, window 100')

@test_case(points=None, hidden=False)
def test_matches_the_book(moving_mean):
    import numpy as np
    from twolink_edu.algos.common import History
    from twolink_edu.grading import checks as c
    rng = np.random.default_rng(23)
    h = History(('return',))
    x = rng.normal(size=350)
    for value in x:
        h.append(**{'return': value})
    c.close(c.call(moving_mean, 'moving_mean', x), h.moving_mean('return', 100), 'moving_mean over 350 episodes')

