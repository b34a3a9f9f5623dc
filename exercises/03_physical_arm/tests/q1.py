from otter.test_files import test_case

OK_FORMAT = False

name = "q1"
points = 2

@test_case(points=None, hidden=False)
def test_values(motor_rate):
    from twolink_edu.grading import checks as c
    c.close(c.call(motor_rate, 'motor_rate', 1.0), -2.0, 'motor_rate(1.0)')
    c.close(c.call(motor_rate, 'motor_rate', -0.25, delta_q=0.2, step_time=0.1), 0.5, 'motor_rate(-0.25, 0.2, 0.1)')

@test_case(points=None, hidden=False)
def test_drives_a_pymunk_joint(motor_rate):
    import pymunk
    from twolink_edu.grading import checks as c
    space = pymunk.Space()
    body = pymunk.Body(1.0, 100.0)
    space.add(body, pymunk.PivotJoint(space.static_body, body, (0, 0)))
    motor = pymunk.SimpleMotor(space.static_body, body, float(c.call(motor_rate, 'motor_rate', 0.5)))
    space.add(motor)
    for _ in range(10):
        space.step(0.005)
    turned = body.angle
    assert turned > 0, f'u = +0.5 turned the joint by {turned:.4f} rad: the wrong way (check the sign)'
    c.close(turned, 0.05, 'the angle turned in one step at u = 0.5', rtol=0.15)

