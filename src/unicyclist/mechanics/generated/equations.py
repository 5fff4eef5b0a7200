"""Equations of motion generated from the Kane derivation. DO NOT EDIT.

Regenerate with ``python -m unicyclist.mechanics.codegen``. Arguments: state
``x``, inputs ``u`` = (Gamma_w, Gamma_t, F), parameters ``p`` in the order of
``PARAM_NAMES``; ``out`` receives the state derivative.
"""

# ruff: noqa
from numba import njit
from numpy import cos, sin

PARAM_NAMES = (
    "m_w",
    "r_w",
    "I1_W",
    "I2_W",
    "I3_W",
    "m_f",
    "r_f",
    "I1_F",
    "I2_F",
    "I3_F",
    "m_t",
    "l_t",
    "I1_T",
    "I2_T",
    "I3_T",
    "f_psi",
    "n_w",
    "n_t",
    "g",
)
SOURCE_DIGEST = "58556aa5d6de97e322dbd824ce727193f079b1000088ab6d63e9228691f49724"
NONLINEAR_STATES = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
    "eta",
    "chi",
    "x",
    "y",
)
A12_STATES = (
    "Omega",
    "theta_dot",
    "theta",
    "phi_dot",
    "phi",
    "psi_dot",
    "psi",
    "eta_dot",
    "eta",
    "chi",
    "x",
    "y",
    "Omega_o",
    "eta_dot_o",
)
INPUTS = ("Gamma_w", "Gamma_t", "F")


@njit(cache=True)
def full_rhs(x, u, p, out):
    """Fully nonlinear model: d/dt of the NONLINEAR_STATES vector."""
    Omega = x[0]
    theta_dot = x[1]
    theta = x[2]
    phi_dot = x[3]
    phi = x[4]
    psi_dot = x[5]
    psi = x[6]
    eta_dot = x[7]
    eta = x[8]
    chi = x[9]
    Gamma_w = u[0]
    Gamma_t = u[1]
    F = u[2]
    m_w = p[0]
    r_w = p[1]
    I1_W = p[2]
    I2_W = p[3]
    I3_W = p[4]
    m_f = p[5]
    r_f = p[6]
    I1_F = p[7]
    I2_F = p[8]
    I3_F = p[9]
    m_t = p[10]
    l_t = p[11]
    I1_T = p[12]
    I2_T = p[13]
    I3_T = p[14]
    f_psi = p[15]
    n_w = p[16]
    n_t = p[17]
    g = p[18]
    c0 = r_w**2
    c1 = l_t * m_t
    c2 = m_f * r_f
    c3 = cos(theta)
    c4 = c3 * r_w
    c5 = c4 * (c1 + c2)
    c6 = sin(phi)
    c7 = m_w * r_w
    c8 = c3 * r_f
    c9 = c8 + r_w
    c10 = c3 * l_t
    c11 = c10 + r_w
    c12 = c6 * (I2_W + r_w * (c11 * m_t + c7 + c9 * m_f))
    c13 = l_t**2
    c14 = c13 * m_t
    c15 = r_f**2
    c16 = c15 * m_f
    c17 = sin(eta)
    c18 = c17**2
    c19 = cos(eta)
    c20 = c19**2
    c21 = c19 * c3
    c22 = c17 * c21 * (I1_T - I2_T)
    c23 = c1 * c6
    c24 = c2 * c6
    c25 = c19 * c6
    c26 = sin(theta)
    c27 = cos(phi)
    c28 = c17 * c27
    c29 = c25 + c26 * c28
    c30 = I2_T * c29
    c31 = c17 * c6
    c32 = c19 * c27
    c33 = -c26 * c32 + c31
    c34 = I1_T * c17 * c33 + I2_F * c6 + c19 * c30 + c23 * (c4 + l_t) + c24 * (c4 + r_f)
    c35 = c0 * m_w
    c36 = c3**2
    c37 = cos(chi)
    c38 = c37**2
    c39 = c26**2
    c40 = sin(chi)
    c41 = c40**2
    c42 = 2 * r_w
    c43 = c42 * c8
    c44 = c10 * c42
    c45 = c27 * c3
    c46 = c26 * c27
    c47 = c17 * c3
    c48 = (
        -I1_F * c26 * c45
        + I1_T * c19 * c3 * c33
        - I1_W * c27 * c37 * c40
        + I3_F * c26 * c27 * c3
        + I3_T * c26 * c27 * c3
        + I3_W * c27 * c37 * c40
        - c1 * c11 * c46
        - c2 * c46 * c9
        - c30 * c47
    )
    c49 = I3_T * c26
    c50 = c6**2
    c51 = c27**2
    c52 = c39 * c51
    c53 = c36 * c51
    c54 = c0 * c50
    c55 = I3_T * c45
    c56 = Gamma_w * n_w
    c57 = c27 * psi_dot
    c58 = c57 * phi_dot
    c59 = I2_W * c58
    c60 = f_psi * psi_dot
    c61 = c37 * phi_dot
    c62 = c40 * c57
    c63 = c61 - c62
    c64 = c40 * phi_dot
    c65 = c37 * c57
    c66 = c64 + c65
    c67 = c63 * c66
    c68 = I3_W * c67
    c69 = I1_W * c67
    c70 = c42 * c58
    c71 = 2 * c58
    c72 = c6 * psi_dot
    c73 = c72 + theta_dot
    c74 = c3 * phi_dot
    c75 = c26 * c57
    c76 = c74 - c75
    c77 = c73**2 + c76**2
    c78 = c26 * c77
    c79 = c26 * phi_dot
    c80 = c45 * psi_dot
    c81 = c79 + c80
    c82 = c76 * c81
    c83 = c58 + c82
    c84 = c3 * c83
    c85 = c81 + eta_dot
    c86 = c17 * theta_dot + c19 * c74 + c33 * psi_dot
    c87 = c85 * c86
    c88 = I3_T * c87
    c89 = c17 * eta_dot
    c90 = c19 * eta_dot
    c91 = phi_dot * psi_dot
    c92 = (
        -c17 * c26 * phi_dot * theta_dot
        - c17 * c27 * c3 * psi_dot * theta_dot
        + c73 * c89
        + c76 * c90
        + c91 * (c26 * c31 - c32)
    )
    c93 = I1_T * c87 - I2_T * c92 - c88
    c94 = c19 * theta_dot
    c95 = -c17 * c74 + c29 * psi_dot + c94
    c96 = (
        I1_T
        * (
            c3 * c32 * psi_dot * theta_dot
            - c73 * c90
            + c76 * c89
            + c79 * c94
            - c91 * (c25 * c26 + c28)
        )
        + I2_T * c85 * c95
        - I3_T * c85 * c95
    )
    c97 = -c96
    c98 = c16 * c83
    c99 = c14 * c83
    c100 = c1 * c26
    c101 = psi_dot**2
    c102 = r_w * (c101 * c50 + phi_dot**2)
    c103 = c102 * c26
    c104 = Omega * r_w
    c105 = c104 * c72
    c106 = c2 * c26
    c107 = c4 * c71
    c108 = I1_F * c82 + I2_F * c58 - I3_F * c82
    c109 = c6 * g
    c110 = c109 * r_w
    c111 = c3 * g
    c112 = Omega * c57
    c113 = c0 * m_f
    c114 = c0 * m_t
    c115 = c112 * c4
    c116 = c101 * c27
    c117 = c116 * c6
    c118 = c116 * c4
    c119 = c73 * c81
    c120 = -c72 * c79 + c79 * theta_dot + c80 * theta_dot
    c121 = c119 + c120
    c122 = c121 * r_w
    c123 = c121 * c3
    c124 = I1_F * c120 + I2_F * c119 - I3_F * c119
    c125 = Omega + c72
    c126 = c125 * c66
    c127 = I1_W * (Omega * c64 + Omega * c65 - c64 * c72) + I2_W * c126 - I3_W * c126
    c128 = c73 * c76
    c129 = c72 * c74 - c74 * theta_dot + c75 * theta_dot
    c130 = I1_F * c128 - I2_F * c128 + I3_F * c129
    c131 = c125 * c63
    c132 = I1_W * c131 - I2_W * c131 + I3_W * (-Omega * c61 + Omega * c62 + c61 * c72)
    c133 = I3_T * c129
    c134 = c86 * c95
    c135 = I1_T * c134
    c136 = I2_T * c134
    c137 = c133 + c135 - c136
    c138 = 2 * c27 * c72 * phi_dot
    c139 = c138 * c4
    c140 = c101 * c26 * c51 * r_w
    c141 = c104 * psi_dot * (c50 + c51)
    c142 = c4 * c83
    c143 = c121 * c46
    m0_0 = I2_W + c0 * (m_f + m_t + m_w)
    m0_1 = c5
    m0_2 = 0
    m0_3 = c12
    m0_4 = 0
    m1_0 = c5
    m1_1 = I1_T * c18 + I2_F + I2_T * c20 + c14 + c16
    m1_2 = c22
    m1_3 = c34
    m1_4 = 0
    m2_0 = 0
    m2_1 = c22
    m2_2 = (
        I1_F * c36
        + I1_T * c20 * c36
        + I1_W * c38
        + I2_T * c18 * c36
        + I3_F * c39
        + I3_T * c39
        + I3_W * c41
        + c35
        + m_f * (c0 + c15 * c36 + c43)
        + m_t * (c0 + c13 * c36 + c44)
    )
    m2_3 = c48
    m2_4 = c49
    m3_0 = c12
    m3_1 = c34
    m3_2 = c48
    m3_3 = (
        I1_F * c52
        + I1_T * c33**2
        + I1_W * c41 * c51
        + I2_F * c50
        + I2_T * c29**2
        + I2_W * c50
        + I3_F * c53
        + I3_T * c53
        + I3_W * c38 * c51
        + c35 * c50
        + m_f * (c15 * c50 + c15 * c52 + c43 * c50 + c54)
        + m_t * (c13 * c50 + c13 * c52 + c44 * c50 + c54)
    )
    m3_4 = c55
    m4_0 = 0
    m4_1 = 0
    m4_2 = c49
    m4_3 = c55
    m4_4 = I3_T
    f0 = (
        c56
        - c59
        + c6 * (F - c60)
        + c68
        - c69
        - r_w * (-c1 * c78 + c1 * c84 - c2 * c78 + c2 * c84 + c7 * c71 + c70 * m_f + c70 * m_t)
    )
    f1 = (
        -c1 * c107
        - c100 * c102
        - c100 * c105
        - c103 * c2
        - c105 * c106
        - c107 * c2
        - c108
        - c17 * c97
        - c19 * c93
        + c26 * c27 * g * l_t * m_t
        + c26 * c27 * g * m_f * r_f
        - c56
        - c98
        - c99
    )
    f2 = (
        c1 * c115
        + c1 * c122
        + c109 * c7
        + c110 * m_f
        + c110 * m_t
        + c111 * c23
        + c111 * c24
        + c112 * c113
        + c112 * c114
        + c112 * c35
        + c113 * c117
        + c114 * c117
        + c115 * c2
        + c117 * c35
        + c118 * c23
        + c118 * c24
        + c122 * c2
        + c123 * c14
        + c123 * c16
        + c124 * c3
        + c127 * c37
        + c130 * c26
        + c132 * c40
        + c137 * c26
        + c21 * c96
        + c47 * (I1_T * c85 * c86 - I2_T * c92 - c88)
    )
    f3 = (
        F
        - c1 * c139
        - c100 * c141
        - c103 * c23
        - c103 * c24
        - c106 * c141
        - c108 * c6
        - c113 * c138
        - c114 * c138
        - c124 * c26 * c27
        - c127 * c27 * c40
        + c130 * c45
        + c132 * c27 * c37
        + c137 * c45
        - c138 * c35
        - c139 * c2
        - c14 * c143
        - c140 * c23
        - c140 * c24
        - c142 * c23
        - c142 * c24
        - c143 * c16
        + c26 * c6 * c77 * l_t * m_t * r_w
        + c26 * c6 * c77 * m_f * r_f * r_w
        - c29 * c93
        - c33 * c97
        - c6 * c98
        - c6 * c99
        - c6 * (c59 - c68 + c69)
        - c60
    )
    f4 = -Gamma_t * n_t + c133 + c135 - c136
    xd = c104 * cos(psi)
    yd = c104 * sin(psi)
    # LU factorisation without pivoting, then substitution
    l = m1_0 / m0_0
    m1_1 = m1_1 - l * m0_1
    m1_2 = m1_2 - l * m0_2
    m1_3 = m1_3 - l * m0_3
    m1_4 = m1_4 - l * m0_4
    f1 = f1 - l * f0
    l = m2_0 / m0_0
    m2_1 = m2_1 - l * m0_1
    m2_2 = m2_2 - l * m0_2
    m2_3 = m2_3 - l * m0_3
    m2_4 = m2_4 - l * m0_4
    f2 = f2 - l * f0
    l = m3_0 / m0_0
    m3_1 = m3_1 - l * m0_1
    m3_2 = m3_2 - l * m0_2
    m3_3 = m3_3 - l * m0_3
    m3_4 = m3_4 - l * m0_4
    f3 = f3 - l * f0
    l = m4_0 / m0_0
    m4_1 = m4_1 - l * m0_1
    m4_2 = m4_2 - l * m0_2
    m4_3 = m4_3 - l * m0_3
    m4_4 = m4_4 - l * m0_4
    f4 = f4 - l * f0
    l = m2_1 / m1_1
    m2_2 = m2_2 - l * m1_2
    m2_3 = m2_3 - l * m1_3
    m2_4 = m2_4 - l * m1_4
    f2 = f2 - l * f1
    l = m3_1 / m1_1
    m3_2 = m3_2 - l * m1_2
    m3_3 = m3_3 - l * m1_3
    m3_4 = m3_4 - l * m1_4
    f3 = f3 - l * f1
    l = m4_1 / m1_1
    m4_2 = m4_2 - l * m1_2
    m4_3 = m4_3 - l * m1_3
    m4_4 = m4_4 - l * m1_4
    f4 = f4 - l * f1
    l = m3_2 / m2_2
    m3_3 = m3_3 - l * m2_3
    m3_4 = m3_4 - l * m2_4
    f3 = f3 - l * f2
    l = m4_2 / m2_2
    m4_3 = m4_3 - l * m2_3
    m4_4 = m4_4 - l * m2_4
    f4 = f4 - l * f2
    l = m4_3 / m3_3
    m4_4 = m4_4 - l * m3_4
    f4 = f4 - l * f3
    a4 = (f4) / m4_4
    a3 = (f3 - m3_4 * a4) / m3_3
    a2 = (f2 - m2_3 * a3 - m2_4 * a4) / m2_2
    a1 = (f1 - m1_2 * a2 - m1_3 * a3 - m1_4 * a4) / m1_1
    a0 = (f0 - m0_1 * a1 - m0_2 * a2 - m0_3 * a3 - m0_4 * a4) / m0_0
    out[0] = a0
    out[1] = a1
    out[2] = x[1]
    out[3] = a2
    out[4] = x[3]
    out[5] = a3
    out[6] = x[5]
    out[7] = a4
    out[8] = x[7]
    out[9] = x[0]
    out[10] = xd
    out[11] = yd


@njit(cache=True)
def full_energy(x, p):
    """Kinetic plus gravitational energy of the full model (J)."""
    Omega = x[0]
    theta_dot = x[1]
    theta = x[2]
    phi_dot = x[3]
    phi = x[4]
    psi_dot = x[5]
    eta_dot = x[7]
    eta = x[8]
    chi = x[9]
    m_w = p[0]
    r_w = p[1]
    I1_W = p[2]
    I2_W = p[3]
    I3_W = p[4]
    m_f = p[5]
    r_f = p[6]
    I1_F = p[7]
    I2_F = p[8]
    I3_F = p[9]
    m_t = p[10]
    l_t = p[11]
    I1_T = p[12]
    I2_T = p[13]
    I3_T = p[14]
    g = p[18]
    c0 = sin(phi)
    c1 = c0 * psi_dot
    c2 = c1 + theta_dot
    c3 = I2_F * c2
    c4 = (1 / 2) * theta_dot
    c5 = I2_W * (Omega + c1)
    c6 = sin(theta)
    c7 = cos(theta)
    c8 = cos(phi)
    c9 = c8 * psi_dot
    c10 = c6 * phi_dot + c7 * c9
    c11 = I3_T * (c10 + eta_dot)
    c12 = c7 * r_f
    c13 = c7 * l_t
    c14 = r_w**2
    c15 = Omega**2
    c16 = phi_dot**2
    c17 = 2 * Omega
    c18 = c1 * c17
    c19 = c0**2 * psi_dot**2
    c20 = I3_F * c10
    c21 = c7 * phi_dot
    c22 = c21 - c6 * c9
    c23 = I1_F * c22
    c24 = (1 / 2) * phi_dot
    c25 = sin(chi)
    c26 = cos(chi)
    c27 = I3_W * (c25 * phi_dot + c26 * c9)
    c28 = I1_W * (-c25 * c9 + c26 * phi_dot)
    c29 = c7 * c8
    c30 = c6 * c8
    c31 = (1 / 2) * psi_dot
    c32 = sin(eta)
    c33 = cos(eta)
    c34 = c0 * c32 - c30 * c33
    c35 = I1_T * (c21 * c33 + c32 * theta_dot + c34 * psi_dot)
    c36 = c0 * c33 + c30 * c32
    c37 = I2_T * (-c21 * c32 + c33 * theta_dot + c36 * psi_dot)
    c38 = r_f**2
    c39 = c2**2
    c40 = c22**2
    c41 = 2 * r_w
    c42 = c22 * c41 * phi_dot
    c43 = c12 * c2
    c44 = c17 * r_w
    c45 = c1 * c41
    c46 = c14 * c15 + c14 * c16 + c14 * c18 + c14 * c19
    c47 = l_t**2
    c48 = c13 * c2
    return (
        (1 / 2) * Omega * c5
        + (1 / 2) * c11 * eta_dot
        + (1 / 2) * c14 * m_w * (c15 + c16 + c18 + c19)
        + c24 * (c20 * c6 + c23 * c7)
        + c24 * (c25 * c27 + c26 * c28)
        + c24 * (c11 * c6 - c32 * c37 * c7 + c33 * c35 * c7)
        + c3 * c4
        + c31 * (c0 * c3 + c20 * c29 - c23 * c30)
        + c31 * (c0 * c5 - c25 * c28 * c8 + c26 * c27 * c8)
        + c31 * (c11 * c29 + c34 * c35 + c36 * c37)
        + c4 * (c32 * c35 + c33 * c37)
        + c8 * g * (m_f * (c12 + r_w) + m_t * (c13 + r_w) + m_w * r_w)
        + (1 / 2) * m_f * (c38 * c39 + c38 * c40 + c42 * r_f + c43 * c44 + c43 * c45 + c46)
        + (1 / 2) * m_t * (c39 * c47 + c40 * c47 + c42 * l_t + c44 * c48 + c45 * c48 + c46)
    )


@njit(cache=True)
def full_constraints(x, xdot, p, out):
    """Velocity of the wheel's contact material point along and across the heading (m/s), given the contact point's ground velocity xdot[10], xdot[11]."""
    Omega = x[0]
    phi = x[4]
    psi_dot = x[5]
    psi = x[6]
    x_dot = xdot[10]
    y_dot = xdot[11]
    r_w = p[1]
    c0 = cos(psi)
    c1 = sin(psi)
    c2 = psi_dot * sin(phi)
    out[0] = c0 * x_dot + c1 * y_dot + c2 * r_w - r_w * (Omega + c2)
    out[1] = c0 * y_dot - c1 * x_dot


@njit(cache=True)
def thesis_rhs(x, u, p, out):
    """The thesis's A.12 model (first order in all perturbations except yaw rate): d/dt of the A12_STATES vector."""
    Omega = x[0]
    theta_dot = x[1]
    theta = x[2]
    phi_dot = x[3]
    phi = x[4]
    psi_dot = x[5]
    psi = x[6]
    Omega_o = x[12]
    eta_dot_o = x[13]
    Gamma_w = u[0]
    Gamma_t = u[1]
    F = u[2]
    m_w = p[0]
    r_w = p[1]
    I1_W = p[2]
    I2_W = p[3]
    I3_W = p[4]
    m_f = p[5]
    r_f = p[6]
    I1_F = p[7]
    I2_F = p[8]
    I3_F = p[9]
    m_t = p[10]
    l_t = p[11]
    I1_T = p[12]
    I2_T = p[13]
    I3_T = p[14]
    f_psi = p[15]
    n_w = p[16]
    n_t = p[17]
    g = p[18]
    c0 = r_w**2
    c1 = c0 * m_f
    c2 = c0 * m_t
    c3 = c0 * m_w
    c4 = c1 + c2 + c3
    c5 = I2_W + c4
    c6 = l_t * m_t
    c7 = m_f * r_f
    c8 = r_w * (c6 + c7)
    c9 = c6 * r_w
    c10 = c7 * r_w
    c11 = c10 + c9
    c12 = r_f**2
    c13 = c12 * m_f
    c14 = l_t**2
    c15 = c14 * m_t
    c16 = c13 + c15
    c17 = I2_F + I2_T + c16
    c18 = 2 * c9
    c19 = 2 * c10
    c20 = I1_F + I1_T + c16
    c21 = Gamma_w * n_w
    c22 = f_psi * psi_dot
    c23 = phi_dot * psi_dot
    c24 = 2 * c23
    c25 = psi_dot**2
    c26 = c18 * c23 + c19 * c23
    c27 = c25 * theta
    c28 = I3_T * eta_dot_o
    c29 = c28 * psi_dot
    c30 = psi_dot * theta_dot
    c31 = Omega * psi_dot
    c32 = g * phi
    c33 = c32 * r_w
    c34 = c25 * phi
    c35 = 2 * c30
    c36 = Omega_o * psi_dot * theta
    c37 = Omega * r_w
    m0_0 = c5
    m0_1 = c8
    m0_2 = 0
    m0_3 = phi * (c11 + c5)
    m0_4 = 0
    m1_0 = c8
    m1_1 = c17
    m1_2 = 0
    m1_3 = phi * (c11 + c17)
    m1_4 = 0
    m2_0 = 0
    m2_1 = 0
    m2_2 = I1_W + c18 + c19 + c20 + c4
    m2_3 = theta * (I3_F + I3_T - c11 - c20)
    m2_4 = 0
    m3_0 = 0
    m3_1 = 0
    m3_2 = 0
    m3_3 = I3_F + I3_T + I3_W
    m3_4 = I3_T
    m4_0 = 0
    m4_1 = 0
    m4_2 = 0
    m4_3 = I3_T
    m4_4 = I3_T
    f0 = (
        -I1_W * c23
        - I2_W * c23
        + I3_W * phi_dot * psi_dot
        - c1 * c24
        - c2 * c24
        + c21
        - c22 * phi
        - c24 * c3
        + c25 * l_t * m_t * r_w * theta
        + c25 * m_f * r_f * r_w * theta
        - c26
    )
    f1 = (
        -I1_F * c23
        + I1_F * c25 * theta
        - I1_T * c23
        + I1_T * c25 * theta
        - I2_F * c23
        - I2_T * c23
        - I3_F * c27
        + I3_F * phi_dot * psi_dot
        - I3_T * c27
        + I3_T * eta_dot_o * phi_dot
        + I3_T * phi_dot * psi_dot
        + c12 * c25 * m_f * theta
        - c13 * c24
        + c14 * c25 * m_t * theta
        - c15 * c24
        - c21
        - c26
        - c29 * theta
        + g * l_t * m_t * theta
        + g * m_f * r_f * theta
    )
    f2 = (
        I1_F * c30
        + I1_T * c30
        + I2_F * c30
        + I2_F * c34
        + I2_T * c30
        + I2_T * c34
        + I2_W * c31
        + I2_W * c34
        - I3_F * c30
        - I3_F * c34
        - I3_T * c30
        - I3_T * c34
        - I3_W * c34
        + c1 * c31
        + c1 * c34
        + c10 * c31
        + c13 * c34
        + c13 * c35
        + c15 * c34
        + c15 * c35
        + c18 * c30
        + c18 * c34
        + c19 * c30
        + c19 * c34
        + c2 * c31
        + c2 * c34
        - c28 * theta_dot
        - c29 * phi
        + c3 * c31
        + c3 * c34
        + c31 * c9
        + c32 * c6
        + c32 * c7
        + c33 * m_f
        + c33 * m_t
        + c33 * m_w
    )
    f3 = F - I2_W * Omega_o * phi_dot - c10 * c36 - c22 - c36 * c9
    f4 = -Gamma_t * n_t
    xd = c37 * cos(psi)
    yd = c37 * sin(psi)
    # LU factorisation without pivoting, then substitution
    l = m1_0 / m0_0
    m1_1 = m1_1 - l * m0_1
    m1_2 = m1_2 - l * m0_2
    m1_3 = m1_3 - l * m0_3
    m1_4 = m1_4 - l * m0_4
    f1 = f1 - l * f0
    l = m2_0 / m0_0
    m2_1 = m2_1 - l * m0_1
    m2_2 = m2_2 - l * m0_2
    m2_3 = m2_3 - l * m0_3
    m2_4 = m2_4 - l * m0_4
    f2 = f2 - l * f0
    l = m3_0 / m0_0
    m3_1 = m3_1 - l * m0_1
    m3_2 = m3_2 - l * m0_2
    m3_3 = m3_3 - l * m0_3
    m3_4 = m3_4 - l * m0_4
    f3 = f3 - l * f0
    l = m4_0 / m0_0
    m4_1 = m4_1 - l * m0_1
    m4_2 = m4_2 - l * m0_2
    m4_3 = m4_3 - l * m0_3
    m4_4 = m4_4 - l * m0_4
    f4 = f4 - l * f0
    l = m2_1 / m1_1
    m2_2 = m2_2 - l * m1_2
    m2_3 = m2_3 - l * m1_3
    m2_4 = m2_4 - l * m1_4
    f2 = f2 - l * f1
    l = m3_1 / m1_1
    m3_2 = m3_2 - l * m1_2
    m3_3 = m3_3 - l * m1_3
    m3_4 = m3_4 - l * m1_4
    f3 = f3 - l * f1
    l = m4_1 / m1_1
    m4_2 = m4_2 - l * m1_2
    m4_3 = m4_3 - l * m1_3
    m4_4 = m4_4 - l * m1_4
    f4 = f4 - l * f1
    l = m3_2 / m2_2
    m3_3 = m3_3 - l * m2_3
    m3_4 = m3_4 - l * m2_4
    f3 = f3 - l * f2
    l = m4_2 / m2_2
    m4_3 = m4_3 - l * m2_3
    m4_4 = m4_4 - l * m2_4
    f4 = f4 - l * f2
    l = m4_3 / m3_3
    m4_4 = m4_4 - l * m3_4
    f4 = f4 - l * f3
    a4 = (f4) / m4_4
    a3 = (f3 - m3_4 * a4) / m3_3
    a2 = (f2 - m2_3 * a3 - m2_4 * a4) / m2_2
    a1 = (f1 - m1_2 * a2 - m1_3 * a3 - m1_4 * a4) / m1_1
    a0 = (f0 - m0_1 * a1 - m0_2 * a2 - m0_3 * a3 - m0_4 * a4) / m0_0
    out[0] = a0
    out[1] = a1
    out[2] = x[1]
    out[3] = a2
    out[4] = x[3]
    out[5] = a3
    out[6] = x[5]
    out[7] = a4
    out[8] = x[7]
    out[9] = x[0]
    out[10] = xd
    out[11] = yd
    out[12] = 0.0
    out[13] = 0.0


@njit(cache=True)
def thesis_energy(x, p):
    """Energy of the carrier-axes (A.8) model at this state (J)."""
    Omega = x[0]
    theta_dot = x[1]
    theta = x[2]
    phi_dot = x[3]
    phi = x[4]
    psi_dot = x[5]
    eta_dot = x[7]
    m_w = p[0]
    r_w = p[1]
    I1_W = p[2]
    I2_W = p[3]
    I3_W = p[4]
    m_f = p[5]
    r_f = p[6]
    I1_F = p[7]
    I2_F = p[8]
    I3_F = p[9]
    m_t = p[10]
    l_t = p[11]
    I1_T = p[12]
    I2_T = p[13]
    I3_T = p[14]
    g = p[18]
    c0 = phi_dot**2
    c1 = sin(phi)
    c2 = c1 * psi_dot
    c3 = c2 + theta_dot
    c4 = (1 / 2) * c3 * theta_dot
    c5 = I2_W * (Omega + c2)
    c6 = sin(theta)
    c7 = cos(theta)
    c8 = cos(phi)
    c9 = c8 * psi_dot
    c10 = c6 * phi_dot + c7 * c9
    c11 = I3_T * (c10 + eta_dot)
    c12 = (1 / 2) * psi_dot
    c13 = c7 * r_f
    c14 = c7 * l_t
    c15 = r_w**2
    c16 = Omega**2
    c17 = 2 * Omega
    c18 = c17 * c2
    c19 = c1**2 * psi_dot**2
    c20 = I3_F * c10
    c21 = -c6 * c9 + c7 * phi_dot
    c22 = c21 * c7
    c23 = (1 / 2) * phi_dot
    c24 = c1 * c3
    c25 = c7 * c8
    c26 = c21 * c6 * c8
    c27 = r_f**2
    c28 = c3**2
    c29 = c21**2
    c30 = 2 * r_w
    c31 = c21 * c30 * phi_dot
    c32 = c13 * c3
    c33 = c17 * r_w
    c34 = c2 * c30
    c35 = c0 * c15 + c15 * c16 + c15 * c18 + c15 * c19
    c36 = l_t**2
    c37 = c14 * c3
    return (
        (1 / 2) * I1_W * c0
        + I2_F * c4
        + I2_T * c4
        + (1 / 2) * Omega * c5
        + (1 / 2) * c11 * eta_dot
        + c12 * (I3_W * c8**2 * psi_dot + c1 * c5)
        + c12 * (-I1_F * c26 + I2_F * c24 + c20 * c25)
        + c12 * (-I1_T * c26 + I2_T * c24 + c11 * c25)
        + (1 / 2) * c15 * m_w * (c0 + c16 + c18 + c19)
        + c23 * (I1_F * c22 + c20 * c6)
        + c23 * (I1_T * c22 + c11 * c6)
        + c8 * g * (m_f * (c13 + r_w) + m_t * (c14 + r_w) + m_w * r_w)
        + (1 / 2) * m_f * (c27 * c28 + c27 * c29 + c31 * r_f + c32 * c33 + c32 * c34 + c35)
        + (1 / 2) * m_t * (c28 * c36 + c29 * c36 + c31 * l_t + c33 * c37 + c34 * c37 + c35)
    )
