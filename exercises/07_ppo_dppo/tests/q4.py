from otter.test_files import test_case

OK_FORMAT = False

name = "q4"
points = 3

@test_case(points=None, hidden=False)
def test_every_sample_once(minibatch_indices):
    import numpy as np
    from twolink_edu.grading import checks as c
    batches = c.call(minibatch_indices, 'minibatch_indices', 103, 16, np.random.default_rng(0))
    sizes = [len(b) for b in batches]
    c.close(sorted(np.concatenate(batches).tolist()), list(range(103)), 'all indices of all minibatches, sorted')
    c.close(sizes, [16] * 6 + [7], 'the minibatch sizes for n = 103, batch_size = 16')

@test_case(points=None, hidden=False)
def test_shuffled_and_seeded(minibatch_indices):
    import numpy as np
    from twolink_edu.grading import checks as c
    a = np.concatenate(c.call(minibatch_indices, 'minibatch_indices', 100, 10, np.random.default_rng(1)))
    b = np.concatenate(c.call(minibatch_indices, 'minibatch_indices', 100, 10, np.random.default_rng(1)))
    d = np.concatenate(c.call(minibatch_indices, 'minibatch_indices', 100, 10, np.random.default_rng(2)))
    assert not np.array_equal(a, np.arange(100)), 'the indices are in order: shuffle them with rng'
    c.close(a, b, 'the minibatches for the same seed')
    assert not np.array_equal(a, d), 'different seeds gave the same minibatches: draw from the rng you are given'

@test_case(points=None, hidden=False)
def test_small_n(minibatch_indices):
    import numpy as np
    from twolink_edu.grading import checks as c
    batches = c.call(minibatch_indices, 'minibatch_indices', 3, 64, np.random.default_rng(3))
    c.close([len(b) for b in batches], [3], 'the minibatch sizes for n = 3, batch_size = 64')

