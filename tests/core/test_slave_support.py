"""pdo_fmu.core.slave_support: parameter book-keeping and modelDescription completion."""

from xml.etree.ElementTree import Element, SubElement

import pytest

from pdo_fmu.core.slave_support import ParameterStore, finish_model_description


def test_incomplete_model_description_is_an_error_naming_the_element():
    # an assert would vanish under python -O and say nothing: the error names what is missing
    root = Element("fmiModelDescription")
    SubElement(root, "CoSimulation")
    with pytest.raises(RuntimeError, match="has no <ModelVariables>"):
        finish_model_description(root, {}, {})


def test_fixed_parameter_refused_after_initialisation():
    logged = []
    store = ParameterStore({"gamma": 0.005}, lambda v: v, logged.append)
    store.setter("gamma")(0.01)
    store.freeze()
    with pytest.raises(ValueError, match=r"gamma = 0.02 is refused: gamma is a fixed parameter"):
        store.setter("gamma")(0.02)
    assert store.values["gamma"] == 0.01 and logged and "it stays 0.01" in logged[0]


def test_non_finite_input_refused_by_name():
    store = ParameterStore({}, lambda v: v, lambda msg: None)
    with pytest.raises(ValueError, match=r"impulse = nan is invalid: allowed a finite real"):
        store.check_input("impulse", float("nan"))


# ------------------------------------------------------------------- FMU states
_HEADER = {"format": "pdo-fmu pythonfmu state", "version": 3, "model": "M", "n_modes": 2,
           "guid": "0123456789abcdef"}


def test_a_state_round_trips_and_its_header_is_json_with_size_and_checksum():
    import hashlib
    import json

    from pdo_fmu.core.slave_support import decode_state, encode_state

    values = {"x": [1e-3, -2.5e-4], "n": 7, "lifecycle": "StepComplete"}
    data = encode_state(_HEADER, values)
    head, _, body = data.partition(b"\n")
    # the documented layout (docs/design.md §2), the checksum computed here
    assert json.loads(head) == {**_HEADER, "size": len(body),
                                "checksum": hashlib.sha256(body).hexdigest()[:16]}
    assert json.loads(body) == values and decode_state(data, _HEADER, "M") == values


def test_every_bit_flip_of_an_encoded_state_is_refused():
    from pdo_fmu.core.slave_support import decode_state, encode_state

    data = encode_state(_HEADER, {"x": [1e-3, 0.0011072], "y": 0.0010872, "n": 12})
    for bit in range(8 * len(data)):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(ValueError, match="fmi2DeSerializeFMUstate refused"):
            decode_state(bytes(flipped), _HEADER, "M")


@pytest.mark.parametrize(("data", "text"), [
    (b"", "are not a state of this M"),
    (b"{}\n{}", "are not a state of this M"),
    (b"\xff\xfe\n", "are not a state of this M"),
])
def test_bytes_that_are_no_state_are_refused_naming_the_header(data, text):
    from pdo_fmu.core.slave_support import decode_state

    with pytest.raises(ValueError, match=text):
        decode_state(data, _HEADER, "M")


def test_a_checksum_made_for_bytes_that_are_not_json_is_refused():
    import json

    from pdo_fmu.core.slave_support import decode_state, state_checksum

    body = b"[" * 100_000  # (a nesting deeper than the parser's recursion limit)
    head = json.dumps({**_HEADER, "size": len(body), "checksum": state_checksum(body)})
    with pytest.raises(ValueError, match="the values are not JSON"):
        decode_state(head.encode() + b"\n" + body, _HEADER, "M")


@pytest.mark.parametrize(("lifecycle", "initialized", "text"), [
    ("EventMode", True, "lifecycle = 'EventMode' is invalid: allowed one of the FMI 2.0"),
    (8, True, "lifecycle = 8 is invalid"),
    ("StepComplete", False, "initialized = False is invalid in state StepComplete: allowed "
                            "True"),
    ("Instantiated", True, "initialized = True is invalid in state Instantiated: allowed "
                           "False"),
    ("StepCanceled", 1, "initialized = 1 is invalid: allowed a bool"),
])
def test_a_lifecycle_outside_fmi2_or_against_the_initialisation_is_refused(lifecycle,
                                                                           initialized, text):
    from pdo_fmu.core.slave_support import check_lifecycle

    with pytest.raises(ValueError, match=text):
        check_lifecycle(lifecycle, initialized)


@pytest.mark.parametrize(("lifecycle", "initialized"), [
    ("Instantiated", False), ("InitializationMode", False), ("StepComplete", True),
    ("StepFailed", True), ("StepCanceled", True), ("Terminated", True), ("Error", True),
    ("Error", False)])
def test_the_fmi2_lifecycles_an_fmu_state_records_are_taken(lifecycle, initialized):
    from pdo_fmu.core.slave_support import check_lifecycle

    check_lifecycle(lifecycle, initialized)


def test_the_model_read_before_initialisation_follows_the_parameters():
    def build(values):
        if not values["Ts"] > 0:
            raise ValueError(f"Ts = {values['Ts']!r} is invalid: allowed 0 < Ts")
        return ("model", values["Ts"])

    logged = []
    store = ParameterStore({"Ts": 0.3}, build, logged.append)
    assert not store.stale
    store.setter("Ts")(0.5)
    assert store.stale and store.follow("fmi2GetReal") == ("model", 0.5) and not store.stale
    store.setter("Ts")(0.0)
    with pytest.raises(ValueError, match=r"^fmi2GetReal is refused: the values read before "
                                         r"initialisation follow the parameters set, and "
                                         r"Ts = 0.0 is invalid"):
        store.follow("fmi2GetReal")
    assert logged and store.stale
