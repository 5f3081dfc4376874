"""sim.limits: the envelope's trials, measured in one shared space as in a rebuilt one."""


def test_envelope_trials_in_one_shared_space_move_as_in_a_rebuilt_space_bit_for_bit():
    from sim.limits import envelope_gains
    from sim.robot import RobotSpec

    directions, spins = (0, 17, 55, 71, 100, 143), (-10.0, -2.5, 0.0, 3.5, 10.0)
    shared = envelope_gains(2.5, RobotSpec(), directions, spins)
    rebuilt = envelope_gains(2.5, RobotSpec(), directions, spins, rebuild=True)
    assert len(shared) == len(directions) * len(spins) * 2
    assert shared == rebuilt  # every step's velocity change, exactly
    assert min(min(trial) for trial in shared) > 1.0  # the trials did accelerate
