"""flipopt ships its annotations: the py.typed marker (PEP 561) sits in the package."""

from importlib import resources


def test_the_package_carries_the_py_typed_marker():
    assert (resources.files("flipopt") / "py.typed").is_file()
