from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 3

@test_case(points=None, hidden=False)
def test_values(distance_reward):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(distance_reward, 'distance_reward', np.array([30.0, 40.0]), np.array([0.0, 0.0])), -0.25, 'distance_reward((30, 40), (0, 0))')
    c.close(c.call(distance_reward, 'distance_reward', np.array([-50.0, 10.0]), np.array([-50.0, 210.0])), -1.0, 'distance_reward((-50, 10), (-50, 210))')

@test_case(points=None, hidden=False)
def test_zero_at_the_centre(distance_reward):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(distance_reward, 'distance_reward', np.array([12.0, -7.0]), np.array([12.0, -7.0])), 0.0, 'distance_reward at the target centre')

@test_case(points=None, hidden=False)
def test_is_euclidean_not_manhattan(distance_reward):
    import numpy as np
    from twolink_edu.grading import checks as c
    c.close(c.call(distance_reward, 'distance_reward', np.array([100.0, 100.0]), np.array([0.0, 0.0])), -np.sqrt(2.0) / 2.0, 'distance_reward((100, 100), (0, 0))')

