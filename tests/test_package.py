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


def test_minimum_versions_pin_every_declared_floor():
    # .ci/minimum-versions.txt (the CI step that installs the lowest allowed versions) pins exactly
    # the direct dependencies of motionkit (runtime + test extra) and models/mcm, each to its floor:
    # raising a floor without the pin, or the pin without the floor, fails here.
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    import re
    from pathlib import Path

    from packaging.requirements import Requirement
    from packaging.version import Version

    root = Path(__file__).resolve().parents[1]

    def name(text):
        return re.sub(r"[-_.]+", "-", text).lower()

    floors = {}
    for pyproject, extras in ((root / "pyproject.toml", ["test"]), (root / "models/mcm/pyproject.toml", [])):
        project = tomllib.loads(pyproject.read_text())["project"]
        for line in project["dependencies"] + [r for extra in extras for r in project["optional-dependencies"][extra]]:
            requirement = Requirement(line)
            bounds = [Version(s.version) for s in requirement.specifier if s.operator in (">=", "==")]
            if requirement.name == "motionkit":  # models/mcm on the package itself
                continue
            assert len(bounds) == 1, f"{pyproject.name}: {line!r} has no single floor"
            key = name(requirement.name)
            floors[key] = max(floors.get(key, bounds[0]), bounds[0])

    pins = {}
    for line in (root / ".ci" / "minimum-versions.txt").read_text().splitlines():
        spec, _, comment = line.partition("#")
        if spec.strip():
            package, version = spec.split("==")
            pins[name(package.strip())] = (Version(version.strip()), comment.strip())

    assert sorted(pins) == sorted(floors)
    for package, floor in floors.items():
        pin, why = pins[package]
        # Equal to the floor, or (with a reason) a later release of the same series: 1.9 -> 1.9.2.
        assert pin == floor or (pin.release[:len(floor.release)] == floor.release and why), (package, floor, pin)
