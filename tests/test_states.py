"""The named state orders and units (unicyclist.states): each unit follows from what the
quantity is, each order from the thesis's models."""

from __future__ import annotations

import pytest

from unicyclist import states


def test_every_unit_follows_from_the_quantity():
    for name, unit in states.UNITS.items():
        if name.startswith("Gamma") or name == "F":
            want = "N m"  # torques
        elif name in ("x", "y"):
            want = "m"  # the contact point on the ground
        elif name.endswith("_dot") or name == "Omega":
            want = "rad/s"  # rates
        else:
            want = "rad"  # angles
        assert unit == want, name
    for order in (states.SIMULATION_STATES, states.MEASURED_STATES, states.FULL_STATES):
        assert set(order) <= set(states.UNITS)


def test_index_finds_names_in_order_and_names_a_missing_one():
    names = ("a", "b", "c")
    assert states.index(names, "c", "a") == [2, 0]
    assert states.index(names) == []
    with pytest.raises(KeyError, match="'d' is not one of"):
        states.index(names, "a", "d")


def test_the_reduced_and_heading_orders_are_the_models_own():
    """3.5.1: the inner loop drops Omega; 4.7.2: the reduced lateral plant drops eta_dot;
    4.8.2: the heading model appends psi; the sensors of chapter 2 read every simulated
    state but the contact point."""
    assert states.LONGITUDINAL_REDUCED_STATES == states.LONGITUDINAL_STATES[1:]
    assert states.LATERAL_REDUCED_STATES == states.LATERAL_STATES[:3]
    assert states.LATERAL_HEADING_STATES == (*states.LATERAL_STATES, "psi")
    assert states.MEASURED_STATES == states.SIMULATION_STATES[:-2]


def test_the_reference_table_is_plain_ascii():
    """The packaged published.toml reads the same in any locale."""
    from importlib import resources

    data = resources.files("unicyclist.verify").joinpath("data/published.toml").read_bytes()
    assert max(data) < 128
