"""The rest-to-rest reference: analytic derivatives, smooth ends, validation."""

import numpy as np
import pytest

from flexarm_core import Move, Reference, ScenarioError


def test_endpoints_and_shape():
    ref = Reference((Move(to=2.0, start=1.0, duration=2.0),))
    r = ref.evaluate(np.array([0.0, 1.0, 2.0, 3.0, 5.0]))
    np.testing.assert_allclose(r[0], [0.0, 0.0, 1.0, 2.0, 2.0], atol=1e-14)


def test_derivatives_match_finite_differences():
    ref = Reference((Move(to=1.5, start=0.2, duration=0.8), Move(to=-0.5, start=1.5, duration=0.5)))
    t = np.linspace(0.0, 2.5, 2001)
    # the 5th derivative jumps where a move starts or ends: keep the stencil off those points
    t = t[np.min(np.abs(t[:, None] - np.array([0.2, 1.0, 1.5, 2.0])), axis=1) > 1e-4]
    r = ref.evaluate(t)
    h = 1e-5
    for k in range(4):
        fd = (ref.evaluate(t + h)[k] - ref.evaluate(t - h)[k]) / (2 * h)
        scale = np.max(np.abs(r[k + 1]))
        assert np.max(np.abs(fd - r[k + 1])) < 1e-5 * scale, f"derivative {k + 1}"


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_derivatives_vanish_at_both_ends(order):
    from flexarm_core.kernel import _SIGMA

    # the polynomial itself, not the clipping: d^k sigma / ds^k is 0 at s = 0 and s = 1
    poly = np.polynomial.Polynomial(_SIGMA[order])
    assert abs(poly(0.0)) < 1e-9 and abs(poly(1.0)) < 1e-9
    assert np.max(np.abs(poly(np.linspace(0, 1, 101)))) > 1.0  # and is not zero everywhere
    # and the trajectory approaches 0 continuously from inside the move
    ref = Reference((Move(to=1.0, start=0.5, duration=1.0),))
    scale = np.max(np.abs(ref.evaluate(np.linspace(0.5, 1.5, 101))[order]))
    near = ref.evaluate(np.array([0.5 + 1e-6, 1.5 - 1e-6]))[order]
    assert np.max(np.abs(near)) < 1e-4 * scale


def test_moves_chain_from_the_previous_target():
    ref = Reference((Move(to=1.0, start=0.0, duration=1.0), Move(to=0.25, start=2.0, duration=1.0)))
    assert ref.as_array()[1, 0] == 1.0
    assert ref.evaluate(2.5)[0] == pytest.approx(0.625)


def test_overlapping_moves_are_rejected_naming_the_move():
    with pytest.raises(ScenarioError) as e:
        Reference.from_dict({"moves": [{"to": 1, "start": 0, "duration": 1},
                                       {"to": 2, "start": 0.5, "duration": 1}]})
    assert e.value.field == "reference.moves.1.start"


@pytest.mark.parametrize("bad,field", [({"duration": 0}, "reference.moves.0.duration"),
                                        ({"duration": -1}, "reference.moves.0.duration"),
                                        ({"start": "x"}, "reference.moves.0.start"),
                                        ({"speed": 1}, "reference.moves.0.speed")])
def test_bad_moves_name_the_field(bad, field):
    with pytest.raises(ScenarioError) as e:
        Reference.from_dict({"moves": [bad]})
    assert e.value.field == field


def test_no_move_holds_still_and_too_many_moves_are_rejected():
    # SPEC 8: no move at all is allowed (the arm held while loads act)
    still = Reference.from_dict({"moves": []})
    assert still.moves == () and still.end_time == 0.0
    assert np.all(still.evaluate(np.linspace(0, 3, 7)) == 0.0)
    with pytest.raises(ScenarioError, match="at most"):
        Reference.from_dict({"moves": [{"start": i, "duration": 0.5} for i in range(100)]})


def test_compiled_reference_equals_the_sigma_polynomials():
    # the kernel's factored derivatives against plain polynomials of the _SIGMA coefficients
    from flexarm_core.kernel import _SIGMA, reference_at

    frm, to, start, dur = 0.25, -1.75, 0.3, 0.7
    out = np.empty(5)
    for t in np.linspace(0.0, 1.2, 241):
        reference_at(t, np.array([frm]), np.array([to]), np.array([start]), np.array([dur]), out)
        s = min(max((t - start) / dur, 0.0), 1.0)
        want = [frm + (to - frm) * np.polynomial.Polynomial(_SIGMA[0])(s)]
        inside = 0.0 < s < 1.0
        want += [(to - frm) / dur**k * np.polynomial.Polynomial(_SIGMA[k])(s) if inside else 0.0
                 for k in range(1, 5)]
        for k in range(5):
            scale = abs(to - frm) / dur**k * np.max(np.abs(_SIGMA[k]))
            assert abs(out[k] - want[k]) <= 1e-12 * scale, (t, k, out[k], want[k])
