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
