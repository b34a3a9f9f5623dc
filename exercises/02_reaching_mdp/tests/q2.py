from otter.test_files import test_case

OK_FORMAT = False

name = "q2"
points = 3

@test_case(points=None, hidden=False)
def test_inside_and_outside(is_inside):
    import numpy as np
    from twolink_edu.grading import checks as c
    g = np.array([50.0, -20.0])
    c.same(c.call(is_inside, 'is_inside', np.array([55.0, -25.0]), g), True, 'is_inside((55, -25), g=(50, -20))')
    c.same(c.call(is_inside, 'is_inside', np.array([75.0, -20.0]), g), False, 'is_inside((75, -20), g=(50, -20))')

@test_case(points=None, hidden=False)
def test_square_not_circle(is_inside):
    import numpy as np
    from twolink_edu.grading import checks as c
    g = np.array([0.0, 0.0])
    c.same(c.call(is_inside, 'is_inside', np.array([9.0, 9.0]), g), True, 'is_inside((9, 9), g=(0, 0)): a corner of the square')
    c.same(c.call(is_inside, 'is_inside', np.array([9.0, 11.0]), g), False, 'is_inside((9, 11), g=(0, 0))')

@test_case(points=None, hidden=False)
def test_edges_and_size(is_inside):
    import numpy as np
    from twolink_edu.grading import checks as c
    g = np.array([0.0, 0.0])
    c.same(c.call(is_inside, 'is_inside', np.array([10.0, -10.0]), g), True, 'is_inside((10, -10), g=(0, 0)): the edge')
    c.same(c.call(is_inside, 'is_inside', np.array([10.0, 0.0]), g, size=10.0), False, 'is_inside((10, 0), size=10)')

