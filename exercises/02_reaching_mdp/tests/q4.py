from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 4

@test_case(points=None, hidden=False)
def test_straight_hold(episode_end):
    from twolink_edu.grading import checks as c
    c.same(tuple(c.call(episode_end, 'episode_end', [True] * 300)), (50, True, False), 'episode_end(inside from step 1)')

@test_case(points=None, hidden=False)
def test_leaving_resets(episode_end):
    from twolink_edu.grading import checks as c
    flags = [True] * 49 + [False] + [True] * 250
    c.same(tuple(c.call(episode_end, 'episode_end', flags)), (100, True, False), 'episode_end(49 in, 1 out, then in)')

@test_case(points=None, hidden=False)
def test_truncation(episode_end):
    from twolink_edu.grading import checks as c
    c.same(tuple(c.call(episode_end, 'episode_end', [False] * 400)), (300, False, True), 'episode_end(never inside)')
    flags = [False] * 251 + [True] * 49
    c.same(tuple(c.call(episode_end, 'episode_end', flags)), (300, False, True), 'episode_end(49 steps in at the end)')

@test_case(points=None, hidden=False)
def test_success_at_the_last_step(episode_end):
    from twolink_edu.grading import checks as c
    flags = [False] * 250 + [True] * 50
    c.same(tuple(c.call(episode_end, 'episode_end', flags)), (300, True, False), 'episode_end(hold completes at step 300)')
    c.same(tuple(c.call(episode_end, 'episode_end', [True] * 5, hold_steps=3, max_steps=10)), (3, True, False), 'episode_end(hold_steps=3)')
    c.raises(ValueError, episode_end, 'episode_end', [False] * 10)

