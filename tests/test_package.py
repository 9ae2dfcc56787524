import subprocess
import sys

import pytest

import motionkit


def test_import_is_light():
    # Importing the package must not pull torch or librosa (slow, optional).
    code = "import sys, motionkit, motionkit.features; print('torch' in sys.modules, 'librosa' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_version_is_the_installed_distribution_version():
    # The one version: what pyproject.toml declares, as installed, equals motionkit.__version__.
    from importlib.metadata import version
    from pathlib import Path

    pyproject = (Path(__file__).resolve().parents[1] / "pyproject.toml").read_text()
    declared = next(line.split("=", 1)[1].strip().strip('"') for line in pyproject.splitlines()
                    if line.startswith("version ="))
    assert motionkit.__version__ == declared == version("motionkit")


def test_ci_runs_the_readme_test_command():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    blocks = [block.split("```", 1)[0].strip() for block in readme.split("```bash")[1:]]
    install_and_demo, test_command = blocks[0], blocks[1]
    assert "motionkit demo" in install_and_demo
    assert "pytest" in test_command
    assert test_command in (root / ".ci" / "run").read_text().splitlines()


def test_every_subpackage_is_installed():
    # A subpackage missing from pyproject's explicit list works in an editable
    # install and vanishes from a wheel (what the CI smoke runs install).
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    declared = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(init.parent.relative_to(root).parts)
        for init in (root / "motionkit").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }
    assert found - declared == set()
