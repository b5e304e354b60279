"""Lint is a test: ruff over the package, the tests and the benchmarks (config: .ruff.toml)."""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_ruff_finds_nothing():
    # the venv's ruff, as `bash .ci/dev lint` runs it
    done = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                           'dftc_ros', 'test', 'bench'],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f'ruff check failed:\n{done.stdout}{done.stderr}'
