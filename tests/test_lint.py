"""The linter, configured once in ruff.toml, passes on the whole tree."""
import shutil
import subprocess

from rosgraph import ROOT, VENV_BIN


def test_ruff_finds_nothing():
    ruff = VENV_BIN / 'ruff' if (VENV_BIN / 'ruff').exists() else shutil.which('ruff')
    assert ruff, 'ruff is not installed: run scripts/setup.sh'
    result = subprocess.run([str(ruff), 'check', '--no-cache', str(ROOT)], capture_output=True, text=True,
                            cwd=ROOT, timeout=120)
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr[-2000:]
