"""Lane code (tmpopt/numerics/batch/lane_code.py) against CasADi's own evaluation, and
the lane kernel's jumps independent of the jumps beside them."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import tmpopt
from tmpopt.design.search.starts import sample_feasible
from tmpopt.numerics.batch import simulate as batch_simulate
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.batch.lane_code import lane_library, recorded_lane_library
from tmpopt.numerics.batch.lanes import lane_kernel
from tmpopt.numerics.simulate import JumpModel, SimulationSettings

from .conftest import PROBLEMS, lane_code_here

pytestmark = pytest.mark.skipif(
    not lane_code_here(), reason="no lane code on this machine (x86-64 AVX2, a C compiler, libmvec)"
)


@pytest.mark.parametrize("variant", [(False, False), (True, False), (False, True), (True, True)])
def test_every_model_variant_has_its_lane_kernel_where_lane_code_runs(variant):
    # A lane kernel that fails to compile falls back to CasADi's kernel silently: the
    # batch is then right but 8x slower, and the lane tests would only have been skipped.
    assert lane_kernel(*variant) is not None


def _every_operation() -> ca.Function:
    """A function of (a, b, c), c in (-1, 1), using every operation the lane code writes."""
    a, b, c = ca.SX.sym("a"), ca.SX.sym("b"), ca.SX.sym("c")
    smooth = [
        a + b, a - b, a * b, a / b, -a, a**2, 2 * a, 1 / b, ca.sqrt(ca.fabs(a)), ca.fabs(a),
        ca.sin(a), ca.cos(a), ca.tan(a), ca.asin(c), ca.acos(c), ca.atan(a),
        ca.exp(a), ca.log(ca.fabs(b) + 1), ca.tanh(a), ca.fabs(b) ** a, ca.fabs(a) ** 0.37,
        ca.atan2(a, b), ca.sign(a),
    ]  # fmt: skip
    logic = [
        ca.fmin(a, b), ca.fmax(a, b), a < b, a <= b, a == b, a != b, ca.logic_not(a),
        ca.logic_and(a, b), ca.logic_or(a, b), ca.if_else(a > 0, b, a),
    ]  # fmt: skip
    return ca.Function("every_operation", [a, b, c], [ca.vertcat(*smooth), ca.vertcat(*logic)])


def test_lane_code_is_casadi_on_every_operation():
    f = _every_operation()
    (lanes,) = lane_library([f]).functions.values()
    rng = np.random.default_rng(3)
    a = np.concatenate([rng.normal(size=61), [0.0, -0.0, 1.5, np.nan, np.inf, -np.inf, 2.0]])
    b = np.concatenate([rng.normal(size=61), [0.0, 0.0, 1.5, 2.0, np.nan, 1.0, np.nan]])
    c = np.tanh(rng.normal(size=a.size))
    smooth, logic = lanes(a, b, c)
    expected = [f(x, y, z) for x, y, z in zip(a, b, c, strict=True)]
    expected_smooth = np.column_stack([np.array(e[0]).ravel() for e in expected])
    expected_logic = np.column_stack([np.array(e[1]).ravel() for e in expected])
    finite = np.isfinite(a) & np.isfinite(b)
    # The vector maths library's transcendental functions: within 4 ulp of libm's (and
    # libm's within one of the value).
    np.testing.assert_allclose(smooth[:, finite], expected_smooth[:, finite], rtol=1e-15,
                               atol=1e-300)  # fmt: skip
    # Comparisons, selections and C's fmin/fmax with NaN and infinities: exactly C's.
    np.testing.assert_array_equal(logic, expected_logic)


def test_a_lane_jump_is_the_same_alone_and_in_any_batch():
    # Each jump's numbers are its own: the lanes beside it (other jumps, the padding)
    # change what a vector computes, never a lane's values, so the Monte Carlo's
    # statistics do not depend on the chunking or the workers.
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    designs = sample_feasible(problem, 21, 4)
    models = [JumpModel.from_design(problem, 6 + i % 5, d) for i, d in enumerate(designs)]
    settings = SimulationSettings.from_problem(problem)
    assert batch_simulate.LANES  # the default path
    together = simulate_batch(models, settings)
    reordered = simulate_batch(models[::-1], settings)
    for i in (0, 7, 20):
        alone = simulate_batch([models[i]], settings)
        assert alone.status[0] == together.status[i] == reordered.status[20 - i]
        for name in ("airtime_s", "clearance_m", "liftoff_time_s", "max_fold_state"):
            value = getattr(together, name)[i]
            np.testing.assert_array_equal(getattr(alone, name)[0], value, err_msg=name)
            np.testing.assert_array_equal(getattr(reordered, name)[20 - i], value, err_msg=name)


def test_a_recorded_lane_library_is_found_without_making_its_functions(tmp_path, monkeypatch):
    # The record names the library and its functions' shapes, so that a process that
    # has made it once does not build the SX functions again to hash their C.
    monkeypatch.setenv("TMPOPT_CACHE_DIR", str(tmp_path))
    made = []

    def make():
        made.append(1)
        return [_every_operation()], None, ""

    a, b, c = np.array([0.3, -1.2, 2.5]), np.array([1.1, 0.4, -0.7]), np.array([0.2, -0.5, 0.9])
    first = recorded_lane_library("every operation", make)
    again = recorded_lane_library("every operation", make)
    assert len(made) == 1 and again.path == first.path
    expected = first.functions["every_operation"](a, b, c)
    for got, want in zip(again.functions["every_operation"](a, b, c), expected, strict=True):
        np.testing.assert_array_equal(got, want)
    # Another recipe, a record that cannot be read, or one whose library is gone: made anew.
    recorded_lane_library("another recipe", make)
    assert len(made) == 2
    for record in tmp_path.glob("lanes-made-*.json"):
        record.write_text("{not json")
    recorded_lane_library("every operation", make)
    assert len(made) == 3
    # A record naming a function its library lacks: made anew, not left to the fallback.
    (record,) = [r for r in tmp_path.glob("lanes-made-*.json") if "every_operation" in
                 r.read_text()]  # fmt: skip
    record.write_text(record.read_text().replace("every_operation", "no_such_function"))
    assert recorded_lane_library("every operation", make) is not None and len(made) == 4
    first.path.unlink()
    remade = recorded_lane_library("every operation", make)
    assert len(made) == 5 and remade.path.exists()
