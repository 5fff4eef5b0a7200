"""Hypothesis strategies for physically valid robots.

Principal moments are built as I1 = b + c, I2 = a + c, I3 = a + b from the second
moments a, b, c >= 0 of a mass distribution along the three axes, so they always obey the
triangle inequality, as a real body's do. Sizes span a toy robot to a human-sized one.
"""

from __future__ import annotations

from hypothesis import strategies as st

from unicyclist.params import Parameters

__all__ = ["robots"]


def _inertias(draw, lo: float, hi: float) -> tuple[float, float, float]:  # type: ignore[no-untyped-def]
    a, b, c = (draw(st.floats(lo, hi)) for _ in range(3))
    return b + c, a + c, a + b


@st.composite
def robots(draw, *, friction: bool = True) -> Parameters:  # type: ignore[no-untyped-def]
    """A random physically valid unicycle robot."""
    r_w = draw(st.floats(0.05, 0.5))
    m_w = draw(st.floats(0.2, 10.0))
    # a wheel: spin-axis moment between a ring's and a disc's, diameters half of it
    i2w = m_w * r_w**2 * draw(st.floats(0.5, 1.0))
    i1w = i3w = i2w / 2 * draw(st.floats(1.0, 1.2))
    i1f, i2f, i3f = _inertias(draw, 0.01, 1.0)
    i1t, i2t, i3t = _inertias(draw, 0.01, 0.5)
    return Parameters(
        m_w=m_w,
        r_w=r_w,
        I1_W=i1w,
        I2_W=i2w,
        I3_W=i3w,
        m_f=draw(st.floats(1.0, 40.0)),
        r_f=draw(st.floats(0.05, 0.8)),
        I1_F=i1f,
        I2_F=i2f,
        I3_F=i3f,
        m_t=draw(st.floats(1.0, 40.0)),
        l_t=draw(st.floats(0.1, 1.2)),
        I1_T=i1t,
        I2_T=i2t,
        I3_T=i3t,
        f_psi=draw(st.floats(0.005, 0.2)) if friction else 0.0,
        n_w=draw(st.floats(1.0, 50.0)),
        n_t=draw(st.floats(1.0, 50.0)),
        g=draw(st.sampled_from([9.81, 3.71, 1.62])),
    )
