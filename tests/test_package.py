import subprocess
import sys

import motionkit


def test_import_is_light():
    # Importing the package must not pull torch or librosa (slow, optional).
    code = "import sys, motionkit, motionkit.features; print('torch' in sys.modules, 'librosa' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_version_string():
    assert motionkit.__version__.count(".") == 2
