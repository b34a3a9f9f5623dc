from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_outside(step_reward):
    from twolink_edu.grading import checks as c
    c.close(c.call(step_reward, 'step_reward', 80.0, False, False), -0.4, 'step_reward(80, False, False)')

@test_case(points=None, hidden=False)
def test_inside_and_the_bonus(step_reward):
    from twolink_edu.grading import checks as c
    c.close(c.call(step_reward, 'step_reward', 4.0, True, False), 0.98, 'step_reward(4, True, False)')
    c.close(c.call(step_reward, 'step_reward', 2.0, True, True), 10.99, 'step_reward(2, True, True)')

@test_case(points=None, hidden=False)
def test_matches_the_environment(step_reward):
    import numpy as np
    from twolink_edu.grading import checks as c
    from twolink_edu.task import ReachTask
    task = ReachTask()
    for d, inside, success in [(0.0, True, True), (150.0, False, False), (7.5, True, False)]:
        want = float(task.reward(np.array(d), np.array(inside), np.array(success)))
        c.close(c.call(step_reward, 'step_reward', d, inside, success), want, f'step_reward({d}, {inside}, {success})')

