import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from schemas.interface import Interface
from schemas.specs import ArraySpec, BoundedArraySpec


class TestArraySpec:
    def test_validate_returns_array_of_spec_dtype(self):
        spec = ArraySpec("effort", (2,), "float64")
        out = spec.validate([1, 2])
        assert out.dtype == np.float64
        np.testing.assert_array_equal(out, [1.0, 2.0])

    def test_whole_floats_convert_to_int_dtype(self):
        out = ArraySpec("step", (1,), "int64").validate(np.array([3.0]))
        assert out.dtype == np.int64 and out[0] == 3

    def test_fractional_floats_rejected_for_int_dtype(self):
        with pytest.raises(ValueError, match=r"^step: expected whole numbers"):
            ArraySpec("step", (1,), "int64").validate(np.array([1.5]))

    def test_wrong_shape_names_spec_and_both_shapes(self):
        with pytest.raises(ValueError) as e:
            ArraySpec("position", (1,), "int64").validate(np.zeros(3))
        assert str(e.value).startswith("position:")
        assert "(1,)" in str(e.value) and "(3,)" in str(e.value)

    def test_scalar_is_not_a_length_one_vector(self):
        with pytest.raises(ValueError, match="shape"):
            ArraySpec("position", (1,), "int64").validate(3)

    @pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
    def test_nonfinite_rejected_with_index(self, bad):
        with pytest.raises(ValueError, match=r"x: non-finite .* \[2\]"):
            ArraySpec("x", (3,)).validate([0.0, 1.0, bad])

    def test_nonfinite_allowed_when_spec_says_so(self):
        out = ArraySpec("x", (2,), allow_nonfinite=True).validate([np.nan, np.inf])
        assert np.isnan(out[0]) and np.isinf(out[1])

    def test_non_numeric_rejected(self):
        with pytest.raises(ValueError, match="numeric"):
            ArraySpec("x", (2,)).validate(np.array(["a", "b"]))

    @pytest.mark.parametrize(
        "shape,dtype", [((1,), "int64"), ((3, 2), "float32"), ((0,), "float64"), ((), "uint8")]
    )
    def test_generate_value_is_valid(self, shape, dtype):
        spec = ArraySpec("x", shape, dtype)
        value = spec.generate_value()
        assert value.shape == shape and value.dtype == np.dtype(dtype)
        np.testing.assert_array_equal(spec.validate(value), value)

    @given(
        hnp.arrays(
            np.float64,
            hnp.array_shapes(min_dims=1, max_dims=3, max_side=4),
            elements=st.floats(-1e9, 1e9),
        )
    )
    def test_any_finite_array_of_the_right_shape_passes(self, arr):
        out = ArraySpec("x", arr.shape).validate(arr)
        np.testing.assert_array_equal(out, arr)


class TestBoundedArraySpec:
    def test_inside_bounds_passes_inclusive(self):
        spec = BoundedArraySpec("s", (3,), minimum=0.0, maximum=1.0)
        np.testing.assert_array_equal(spec.validate([0.0, 0.5, 1.0]), [0.0, 0.5, 1.0])

    @pytest.mark.parametrize("values", [[-0.01, 0.5, 0.5], [0.5, 0.5, 1.01]])
    def test_outside_bounds_rejected_naming_spec_and_bounds(self, values):
        with pytest.raises(ValueError) as e:
            BoundedArraySpec("s", (3,), minimum=0.0, maximum=1.0).validate(values)
        msg = str(e.value)
        assert msg.startswith("s: values must lie in [0.0, 1.0]")
        bad = 0 if values[0] < 0 else 2
        assert f"[{bad}]" in msg

    def test_still_checks_shape_and_finiteness(self):
        spec = BoundedArraySpec("s", (2,))
        with pytest.raises(ValueError, match="shape"):
            spec.validate([0.5])
        with pytest.raises(ValueError, match="non-finite"):
            spec.validate([0.5, np.nan])

    def test_minimum_above_maximum_rejected(self):
        with pytest.raises(ValueError, match="minimum 2.0 is greater than maximum 1.0"):
            BoundedArraySpec("s", (1,), minimum=2.0, maximum=1.0)

    def test_equal_bounds_allowed(self):
        spec = BoundedArraySpec("s", (2,), minimum=0.5, maximum=0.5)
        spec.validate([0.5, 0.5])

    @pytest.mark.parametrize("lo,hi", [(0.0, 1.0), (-1.0, 1.0), (-3.0, -2.0)])
    def test_generate_value_is_valid(self, lo, hi):
        spec = BoundedArraySpec("s", (4,), minimum=lo, maximum=hi)
        value = spec.generate_value()
        assert value.shape == (4,)
        spec.validate(value)

    @given(
        st.floats(-10, 10),
        st.floats(0, 10),
        st.lists(st.floats(0, 1), min_size=1, max_size=6),
    )
    def test_values_inside_pass_and_values_outside_fail(self, lo, width, fractions):
        hi = lo + width
        spec = BoundedArraySpec("s", (len(fractions),), minimum=lo, maximum=hi)
        inside = np.clip(lo + np.array(fractions) * width, lo, hi)
        spec.validate(inside)
        outside = inside.copy()
        outside[0] = hi + 1.0
        with pytest.raises(ValueError, match="must lie in"):
            spec.validate(outside)


class TestInterface:
    def test_counts_must_be_non_negative(self):
        with pytest.raises(ValueError, match="n_sensors"):
            Interface(n_sensors=-1, n_actions=2)

    def test_names_must_match_counts(self):
        with pytest.raises(ValueError, match="3 sensors but 2 sensor names"):
            Interface(n_sensors=3, n_actions=1, sensor_names=("a", "b"))
        with pytest.raises(ValueError, match="1 actions but 2 action names"):
            Interface(n_sensors=0, n_actions=1, action_names=("a", "b"))

    def test_names_optional(self):
        iface = Interface(n_sensors=3, n_actions=2)
        assert iface.sensor_names == () and iface.n_basic == 0
