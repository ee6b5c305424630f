"""Fixtures of the Python tests; the helpers they use are in support.py (its docstring lists the
environment CTest sets)."""

import os

import pytest

import depthavoid as da
from support import DATA_DIR, PAIRS, nominal_geometry


def pytest_configure(config):
    config.addinivalue_line("markers", "cli: compares with the depthavoid command (needs DEPTHAVOID_CLI)")


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("DEPTHAVOID_CLI")
    if not path or not os.access(path, os.X_OK):
        pytest.fail("DEPTHAVOID_CLI must name the built depthavoid command (CTest sets it); "
                    "run the suite without it as pytest -m 'not cli'")
    return path


@pytest.fixture(scope="session")
def pairs(tmp_path_factory):
    """The bundled pairs as dicts with absolute paths; calibrations written where missing."""
    out = []
    calib_dir = tmp_path_factory.mktemp("calib")
    for name, left, right, calib in PAIRS:
        left_path, right_path = DATA_DIR / left, DATA_DIR / right
        if calib is None:
            image = da.read_image(str(left_path))
            calib_path = calib_dir / f"{name}.yaml"
            da.write_geometry_yaml(str(calib_path), nominal_geometry(image.shape[1], image.shape[0]))
        else:
            calib_path = DATA_DIR / calib
        out.append({"name": name, "left": str(left_path), "right": str(right_path), "calib": str(calib_path)})
    return out


@pytest.fixture(scope="session")
def motorcycle(pairs):
    return pairs[0]


