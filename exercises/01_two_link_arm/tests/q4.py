from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 3

@test_case(points=None, hidden=False)
def test_inside_and_outside(reachable):
    from twolink_edu.grading import checks as c
    c.same(c.call(reachable, 'reachable', 120.0, -50.0), True, 'reachable(120, -50)')
    c.same(c.call(reachable, 'reachable', 150.0, 150.0), False, 'reachable(150, 150)')

@test_case(points=None, hidden=False)
def test_the_hole(reachable):
    from twolink_edu.grading import checks as c
    c.same(c.call(reachable, 'reachable', 10.0, 0.0, l1=100.0, l2=60.0), False, 'reachable(10, 0, l1=100, l2=60)')
    c.same(c.call(reachable, 'reachable', 0.0, 0.0), True, 'reachable(0, 0) with equal links')

@test_case(points=None, hidden=False)
def test_rims_are_included(reachable):
    from twolink_edu.grading import checks as c
    c.same(c.call(reachable, 'reachable', 0.0, -200.0), True, 'reachable(0, -200), the outer rim')
    c.same(c.call(reachable, 'reachable', 40.0, 0.0, l1=100.0, l2=60.0), True, 'reachable(40, 0, l1=100, l2=60), the inner rim')

