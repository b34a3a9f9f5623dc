from otter.test_files import test_case

OK_FORMAT = False

name = "q3"
points = 3

@test_case(points=None, hidden=False)
def test_the_book_arm(holding_torque):
    from twolink_edu.grading import checks as c
    c.close(c.call(holding_torque, 'holding_torque', 1.0, 1.0, 100.0, 100.0, 981.0), 196200.0, 'holding_torque(1, 1, 100, 100, 981)')

@test_case(points=None, hidden=False)
def test_each_link(holding_torque):
    from twolink_edu.grading import checks as c
    c.close(c.call(holding_torque, 'holding_torque', 2.0, 0.0, 100.0, 50.0, 10.0), 1000.0, 'holding_torque(m2=0)')
    c.close(c.call(holding_torque, 'holding_torque', 0.0, 1.0, 100.0, 50.0, 10.0), 1250.0, 'holding_torque(m1=0)')

@test_case(points=None, hidden=False)
def test_no_gravity(holding_torque):
    from twolink_edu.grading import checks as c
    c.close(c.call(holding_torque, 'holding_torque', 1.0, 1.0, 100.0, 100.0, 0.0), 0.0, 'holding_torque(g=0)')

