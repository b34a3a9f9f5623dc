from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_full_windows_only(episodes_to_success):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(episodes_to_success, 'episodes_to_success', np.ones(30), window=10), 10.0, 'episodes_to_success(all successes, window=10)')

@test_case(points=None, hidden=False)
def test_by_hand(episodes_to_success):
    import numpy as np
    from twolink_edu.grading import checks as c
    s = np.array([0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0])
    c.close(c.call(episodes_to_success, 'episodes_to_success', s, level=0.8, window=5), 7.0, 'level 0.8, window 5')
    c.close(c.call(episodes_to_success, 'episodes_to_success', s, level=1.0, window=5), 8.0, 'level 1.0, window 5')

@test_case(points=None, hidden=False)
def test_never(episodes_to_success):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(episodes_to_success, 'episodes_to_success', np.tile([1, 0], 200)), np.nan, 'episodes_to_success at 50 % success')
    c.close(c.call(episodes_to_success, 'episodes_to_success', np.ones(50)), np.nan, 'episodes_to_success with fewer episodes than the window')

