"""The fast paths of the laws (force_tuple, force_from) against the paper's form in numpy.

``dftc_ros.core.reference`` writes eqs. (16), (26), (27) and the sampled continuous law as the
paper prints them; the laws of ``discrete`` and ``continuous`` rearrange eq. (27) and run on
plain floats with precomputed constants. Both must give the same F_k to 1e-12 relative
(‖ΔF‖ ≤ 1e-12 ‖F‖) wherever the paper's form is defined.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dftc_ros.core import reference
from dftc_ros.core.certificate import Certificate, ForceCommand
from dftc_ros.core.continuous import ContinuousGains, SampledContinuousFTSLaw
from dftc_ros.core.discrete import DENOMINATOR_FLOOR, DiscreteFTSLaw, DiscreteGains, command
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.model import VehicleModel

RTOL = 1e-12

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
unit_vector = st.tuples(finite, finite, finite)


@st.composite
def spd_matrices(draw):
    """A random SPD 3×3 gain, row-major 9-tuple: A Aᵀ + c I, or a positive diagonal.

    The laws take a shorter path for a diagonal gain (the paper's P = 4 I, P_r = 5 I).
    """
    shift = draw(st.floats(0.05, 5.0))
    if draw(st.booleans()):
        return tuple(float(x) for x in np.diag([shift + x * x for x in draw(unit_vector)]).ravel())
    a = np.array(draw(st.lists(finite, min_size=9, max_size=9))).reshape(3, 3)
    return tuple(float(x) for x in (a @ a.T + shift * np.eye(3)).ravel())


@st.composite
def cases(draw):
    """(model, P, β, κ, p, b, v, d0, d1, d2) with errors of 1 mm to 10 m (regular points)."""
    model = VehicleModel(draw(st.floats(0.1, 20.0)),
                         draw(st.sampled_from((0.001, 0.01, 0.05, 0.1, 0.5))),
                         draw(st.sampled_from(((0.0, 0.0, 9.81), (0.0, 0.0, -9.81)))))
    P = draw(spd_matrices())
    beta, kappa = draw(st.floats(1e-3, 2.0)), draw(st.floats(1e-3, 2.0))
    p = draw(st.floats(1.05, 1.95))
    scale = 10.0 ** draw(st.floats(-3.0, 1.0))
    vectors = [tuple(scale * x for x in draw(unit_vector)) for _ in range(5)]
    b, v, d0, d1, d2 = vectors
    return model, P, beta, kappa, p, b, v, d0, d1, d2


def assert_same_force(ours, ref):
    ours, ref = np.asarray(ours, dtype=float), np.asarray(ref, dtype=float)
    assert np.all(np.isfinite(ref))
    assert np.linalg.norm(ours - ref) <= RTOL * np.linalg.norm(ref)


def regular(*vectors):
    """True when no error vector is (nearly) zero, where the paper's form is singular."""
    return all(np.linalg.norm(x) > 1e-4 for x in vectors)


@settings(max_examples=300, deadline=None)
@given(cases())
def test_discrete_force_equals_the_papers_eq_27(case):
    model, P, beta, kappa, p, b, v, d0, d1, d2 = case
    gains = DiscreteGains(P, beta, kappa, p)
    law = DiscreteFTSLaw(model, gains)
    e0 = np.subtract(b, d0)
    e1 = np.add(b, model.dt * np.asarray(v)) - d1
    lvec = reference.surface(e0, e1, P, beta, p)
    if not regular(e0, e1, lvec):
        return
    ref = reference.discrete_force(model, gains, b, v, d0, d1, d2)
    result = law.force_tuple(b, v, d0, d1, d2)
    assert_same_force(result[0], ref)
    assert law.force_from(b, v, d0, d1, d2).force == result[0]
    # the certificate: l_k of eq. (16) and 𝒱_{k+1} = 𝓛² 𝒱_k of eqs. (29)-(30)
    surface, lyapunov, lyapunov_next = result[3], result[5], result[6]
    np.testing.assert_allclose(surface, lvec, rtol=RTOL, atol=RTOL * np.linalg.norm(lvec))
    contraction = reference.surface_contraction(lvec, kappa, p)
    np.testing.assert_allclose(lyapunov, 0.5 * lvec @ lvec, rtol=RTOL)
    np.testing.assert_allclose(lyapunov_next, contraction ** 2 * lyapunov, rtol=RTOL)


@settings(max_examples=300, deadline=None)
@given(cases())
def test_continuous_force_equals_the_numpy_form(case):
    model, P, _, kappa, p, b, v, bd, vd, ad = case
    gains = ContinuousGains(P, kappa, p)
    law = SampledContinuousFTSLaw(model, gains)
    result = law.force_tuple(b, v, bd, vd, ad)
    if not regular(np.subtract(b, bd), result[3]):    # b̃ = 0 or s = 0: the numpy form is nan
        return
    ref = reference.continuous_force(model, gains, b, v, bd, vd, ad)
    assert_same_force(result[0], ref)
    assert law.force_from(b, v, bd, vd, ad).force == result[0]


@pytest.mark.parametrize('law_class, gains', [
    (DiscreteFTSLaw, DiscreteGains((4.0, 5.0, 6.0), 0.01, 0.009, 1.2)),
    (SampledContinuousFTSLaw, ContinuousGains((5.0,), 0.8, 1.3)),
], ids=['discrete', 'continuous'])
def test_force_from_is_force_tuple_in_a_command(law_class, gains):
    model = VehicleModel(4.0, 0.02, (0.0, 0.0, 9.81))
    rng = np.random.default_rng(7)
    inputs = [[tuple(float(x) for x in rng.uniform(-2.0, 2.0, 3)) for _ in range(5)]
              for _ in range(200)]
    free = law_class(model, gains)
    limit = float(np.median([free.force_from(*args).thrust for args in inputs]))
    law = law_class(model, gains, limit)
    clipped = 0
    for args in inputs:
        force, *fields = law.force_tuple(*args)
        built = ForceCommand(force, Certificate(*fields))
        fast = law.force_from(*args)
        assert type(fast) is ForceCommand and type(fast.certificate) is Certificate
        assert fast == built
        assert repr(fast) == repr(built)
        assert hash(fast) == hash(built)
        clipped += fast.certificate.saturated
        assert fast.thrust <= limit * (1.0 + 1e-15)
    assert 50 < clipped < 150  # both branches of the inlined saturation ran


def test_command_builds_the_same_immutable_records_as_the_constructors():
    # command() and the laws' force_from call tuple.__new__ directly, past the generated
    # __new__ of the named tuples: the objects must be the ones the constructors build.
    assert Certificate._fields == ('position_error', 'velocity_error', 'surface',
                                   'position_lyapunov', 'lyapunov', 'lyapunov_next',
                                   'saturated')
    assert ForceCommand._fields == ('force', 'certificate')
    values = ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0), 1.0, 2.0, 3.0, True)
    built = command((0.5, 0.5, 0.5), *values)
    assert type(built) is ForceCommand and type(built.certificate) is Certificate
    assert [getattr(built.certificate, name) for name in Certificate._fields] == list(values)
    assert built == ForceCommand((0.5, 0.5, 0.5), Certificate(*values))
    assert repr(built) == repr(ForceCommand((0.5, 0.5, 0.5), Certificate(*values)))
    assert Certificate(*values[:6]).saturated is False
    with pytest.raises(AttributeError):
        built.certificate.lyapunov = 0.0
    with pytest.raises(AttributeError):
        built.force = (0.0, 0.0, 0.0)


@pytest.mark.parametrize('law_class, gains_class', [
    (DiscreteFTSLaw, DiscreteGains), (SampledContinuousFTSLaw, ContinuousGains)])
def test_setting_model_gains_or_limit_refreshes_the_step_constants(law_class, gains_class):
    args = ((1.0, 0.0, 0.0), (0.1, 0.2, 0.0), (0.0, 0.6, 0.0), (0.01, 0.6, 0.004),
            (0.02, 0.599, 0.008))
    law = law_class(VehicleModel(), gains_class())
    model, gains = VehicleModel(2.0, 0.05, (0.0, 0.0, 9.81)), gains_class(p=1.5)
    # each setter rebuilds both step functions: compare with a law built with the values
    for name, value, fresh in (('model', model, law_class(model, gains_class())),
                               ('gains', gains, law_class(model, gains)),
                               ('max_thrust', 10.0, law_class(model, gains, 10.0))):
        before = law.force_tuple(*args)
        setattr(law, name, value)
        assert law.force_tuple(*args) != before
        assert law.force_tuple(*args) == fresh.force_tuple(*args)
        assert law.force_from(*args) == fresh.force_from(*args)
    with pytest.raises(InvalidParameterError, match='max_thrust'):
        law.max_thrust = -1.0


@pytest.mark.parametrize('law', [DiscreteFTSLaw(VehicleModel(), DiscreteGains()),
                                 SampledContinuousFTSLaw(VehicleModel(), ContinuousGains())],
                         ids=['discrete', 'continuous'])
def test_a_non_finite_force_is_refused_by_the_fast_path(law):
    with pytest.raises(InvalidStateError, match='non-finite force'):
        law.force_tuple((1.0, 0.0, 0.0), (1e308, 0.0, 0.0), (0.0, 0.0, 0.0),
                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


# the step functions against the methods they replaced -------------------------------------
#
# The laws' force_tuple used to be a method that unpacked a tuple of step constants on each
# call (commit c543cb1); these are its bodies, unchanged but for reading the constants from
# the law. The closures of discrete_step / continuous_step must give the same bits.

def previous_discrete_tuple(law, b, v, d0, d1, d2):
    m, dt, g, gains = law.model.mass, law.model.dt, law.model.gravity, law.gains
    (k, inv_dt, mgx, mgy, mgz, beta, two_beta, kappa, r) = (
        m / dt, 1.0 / dt, m * g[0], m * g[1], m * g[2], gains.beta, 2.0 * gains.beta,
        gains.kappa, 1.0 - 1.0 / gains.p)
    pa, pb, pc, pd, pe, pf, pg, ph, pi = gains.P
    bx, by, bz = b
    vx, vy, vz = v
    d0x, d0y, d0z = d0
    d1x, d1y, d1z = d1
    d2x, d2y, d2z = d2
    e0x, e0y, e0z = bx - d0x, by - d0y, bz - d0z
    e1x, e1y, e1z = bx + dt * vx - d1x, by + dt * vy - d1y, bz + dt * vz - d1z
    wx, wy, wz = e1x - e0x, e1y - e0y, e1z - e0z
    if not any(gains.P[i] for i in (1, 2, 3, 5, 6, 7)):
        q0 = e0x * (pa * e0x) + e0y * (pe * e0y) + e0z * (pi * e0z)
        q1 = e1x * (pa * e1x) + e1y * (pe * e1y) + e1z * (pi * e1z)
    else:
        q0 = (e0x * (pa * e0x + pb * e0y + pc * e0z) + e0y * (pd * e0x + pe * e0y + pf * e0z)
              + e0z * (pg * e0x + ph * e0y + pi * e0z))
        q1 = (e1x * (pa * e1x + pb * e1y + pc * e1z) + e1y * (pd * e1x + pe * e1y + pf * e1z)
              + e1z * (pg * e1x + ph * e1y + pi * e1z))
    v0 = 0.5 * q0
    s0 = (2.0 * v0) ** r
    s1 = q1 ** r
    c0 = beta / (s0 if s0 > DENOMINATOR_FLOOR else DENOMINATOR_FLOOR) if s0 > 0.0 else 0.0
    lx, ly, lz = wx + c0 * (e1x + e0x), wy + c0 * (e1y + e0y), wz + c0 * (e1z + e0z)
    ll = lx * lx + ly * ly + lz * lz
    sl = ll ** r
    L = (sl - kappa) / (sl + kappa)
    den = s1 + beta
    a1, a2 = s1 * L / den, two_beta / den
    ux, uy, uz = a1 * lx - a2 * e1x, a1 * ly - a2 * e1y, a1 * lz - a2 * e1z
    nx = (ux + d2x - d1x) / dt
    ny = (uy + d2y - d1y) / dt
    nz = (uz + d2z - d1z) / dt
    fx, fy, fz = k * (nx - vx) - mgx, k * (ny - vy) - mgy, k * (nz - vz) - mgz
    if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fz)):
        raise InvalidStateError('non-finite force')
    clipped = False
    if law.max_thrust > 0.0:
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > law.max_thrust:
            scale = law.max_thrust / norm
            fx, fy, fz, clipped = fx * scale, fy * scale, fz * scale, True
    lyap = 0.5 * ll
    return ((fx, fy, fz), (e0x, e0y, e0z), (wx * inv_dt, wy * inv_dt, wz * inv_dt),
            (lx, ly, lz), v0, lyap, L * L * lyap, clipped)


def previous_continuous_tuple(law, b, v, bd, vd, ad):
    m, dt, (gx, gy, gz), gains = law.model.mass, law.model.dt, law.model.gravity, law.gains
    a, bb, c, d, e, f, gg, h, i = gains.P_r
    kappa_t, r = gains.kappa_t, 1.0 - 1.0 / gains.p
    two_r = 2.0 * r
    bx, by, bz = b
    vx, vy, vz = v
    bdx, bdy, bdz = bd
    vdx, vdy, vdz = vd
    adx, ady, adz = ad
    ex, ey, ez = bx - bdx, by - bdy, bz - bdz
    wx, wy, wz = vx - vdx, vy - vdy, vz - vdz
    if not any(gains.P_r[j] for j in (1, 2, 3, 5, 6, 7)):
        px, py, pz = a * ex, e * ey, i * ez
        qx, qy, qz = a * wx, e * wy, i * wz
    else:
        px, py, pz = (a * ex + bb * ey + c * ez, d * ex + e * ey + f * ez,
                      gg * ex + h * ey + i * ez)
        qx, qy, qz = (a * wx + bb * wy + c * wz, d * wx + e * wy + f * wz,
                      gg * wx + h * wy + i * wz)
    w = ex * px + ey * py + ez * pz
    if w > 0.0:
        wr = (w if w > DENOMINATOR_FLOOR else DENOMINATOR_FLOOR) ** -r
        cross = two_r * (ex * qx + ey * qy + ez * qz) / w
    else:
        wr, cross = 0.0, 0.0
    sx, sy, sz = wx + px * wr, wy + py * wr, wz + pz * wr
    dx, dy, dz = wr * (qx - cross * px), wr * (qy - cross * py), wr * (qz - cross * pz)
    ss = sx * sx + sy * sy + sz * sz
    k_s = kappa_t * ss ** -r if ss > 0.0 else 0.0
    fx = m * (-k_s * sx - dx + adx - gx)
    fy = m * (-k_s * sy - dy + ady - gy)
    fz = m * (-k_s * sz - dz + adz - gz)
    if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fz)):
        raise InvalidStateError('non-finite force')
    clipped = False
    if law.max_thrust > 0.0:
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > law.max_thrust:
            scale = law.max_thrust / norm
            fx, fy, fz, clipped = fx * scale, fy * scale, fz * scale, True
    lyap = 0.5 * ss
    return ((fx, fy, fz), (ex, ey, ez), (wx, wy, wz), (sx, sy, sz),
            0.5 * w, lyap, lyap - dt * k_s * ss, clipped)


@st.composite
def step_cases(draw, discrete: bool):
    """A law (random model, gains, thrust limit) and its five input vectors.

    The inputs include the singular points: b̃_k = 0 exactly, b̃_{k+1} = 0 exactly and (both
    at once, or v = 0 on top) l_k = 0 for the discrete law; b̃ = 0 and s = 0 for the
    continuous one; b̃ so small (1e-160 to 1e-45 m) that DENOMINATOR_FLOOR applies; and
    limits low enough that the force is clipped.
    """
    model = VehicleModel(draw(st.floats(0.1, 20.0)),
                         draw(st.sampled_from((0.001, 0.01, 0.05, 0.1, 0.5))),
                         draw(st.tuples(st.sampled_from((0.0, -0.0, 0.5)),
                                        st.sampled_from((0.0, -0.0, -0.3)),
                                        st.sampled_from((9.81, -9.81, 0.0)))))
    P, kappa, p = draw(spd_matrices()), draw(st.floats(1e-3, 2.0)), draw(st.floats(1.05, 1.95))
    max_thrust = draw(st.sampled_from((0.0, 0.0, 1e-3, 1.0, 20.0, 1e3)))
    if discrete:
        law = DiscreteFTSLaw(model, DiscreteGains(P, draw(st.floats(1e-3, 2.0)), kappa, p),
                             max_thrust)
    else:
        law = SampledContinuousFTSLaw(model, ContinuousGains(P, kappa, p), max_thrust)
    scale = 10.0 ** draw(st.floats(-3.0, 1.0))
    b, v, x0, x1, x2 = [tuple(scale * x for x in draw(unit_vector)) for _ in range(5)]
    singular = draw(st.sampled_from(('regular', 'e0', 'e1', 'both', 'rest', 'tiny')))
    if singular == 'tiny':
        tiny = 10.0 ** draw(st.floats(-160.0, -45.0))
        b, x0 = tuple(tiny * x for x in draw(unit_vector)), (0.0, 0.0, 0.0)
    if singular == 'rest':
        v = (0.0, 0.0, 0.0)
    if singular in ('e0', 'both', 'rest'):
        x0 = b                                       # b̃_k = 0 (continuous: b̃ = 0)
    if singular in ('e1', 'both', 'rest'):
        if discrete:                                 # b̃_{k+1} = b_k + Δt v_k - b^d_{k+1} = 0
            x1 = tuple(bi + model.dt * vi for bi, vi in zip(b, v))
        else:                                        # ṽ = 0: with b̃ = 0, s = 0
            x1 = v
    return law, (b, v, x0, x1, x2)


def bits(value):
    """The exact value, sign of zero included: repr of a float round-trips."""
    return repr(value)


@pytest.mark.parametrize('discrete', [True, False], ids=['discrete', 'continuous'])
@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_step_functions_give_the_bits_of_the_methods_they_replaced(discrete, data):
    law, args = data.draw(step_cases(discrete))
    previous = previous_discrete_tuple if discrete else previous_continuous_tuple
    try:
        expected = previous(law, *args)
    except InvalidStateError:
        with pytest.raises(InvalidStateError):
            law.force_tuple(*args)
        return
    result = law.force_tuple(*args)
    assert bits(result) == bits(expected)
    command_ = law.force_from(*args)
    assert bits((command_.force, *command_.certificate)) == bits(expected)
    if (discrete and args[0] == args[2] and args[1] == (0.0, 0.0, 0.0)
            and args[3] == args[0]):
        assert result[3] == (0.0, 0.0, 0.0)          # l_k = 0 exactly was reached


@pytest.mark.parametrize('tiny', [1e-150, 1e-120, 1e-60, 1e-51])
@pytest.mark.parametrize('discrete', [True, False], ids=['discrete', 'continuous'])
def test_step_functions_keep_the_floor_of_the_singular_point(discrete, tiny):
    # (b̃ᵀPb̃)^{1-1/p} below DENOMINATOR_FLOOR (1e-150 and 1e-120 for the discrete law at
    # p = 1.95, every size here for the continuous one): the floored branch is taken.
    model = VehicleModel(4.0, 0.01, (0.0, 0.0, 9.81))
    if discrete:
        law, previous = DiscreteFTSLaw(model, DiscreteGains(2.0, 0.5, 0.2, 1.95)), \
            previous_discrete_tuple
    else:
        law, previous = SampledContinuousFTSLaw(model, ContinuousGains(2.0, 0.5, 1.95)), \
            previous_continuous_tuple
    args = ((tiny, -tiny, 0.5 * tiny), (0.1, 0.0, -0.2), (0.0, 0.0, 0.0), (0.001, 0.0, -0.002),
            (0.002, 0.0, -0.004))
    assert bits(law.force_tuple(*args)) == bits(previous(law, *args))
