"""Start-up: `cnc <command> --help` builds every sub-command's parser without importing numpy or the pipeline
(the CPU budget of `cnc post --help` is measured in tools/bench_post.py; here only what is imported)."""

from __future__ import annotations

import subprocess
import sys

import pytest

CODE = """
import sys
from cnc.cli import main
try:
    main([{argv}])
except SystemExit:
    pass
heavy = sorted(m for m in ("numpy", "scipy", "can", "cnc.gcode", "cnc.post", "cnc.audit") if m in sys.modules)
print("heavy:" + ",".join(heavy))
"""


@pytest.mark.parametrize("argv", ["'--help'", "'post', '--help'", "'canon', '--help'", "'audit', '--help'",
                                  "'stream', '--help'", "'regress', '--help'"])
def test_help_imports_nothing_heavy(argv):
    out = subprocess.run([sys.executable, "-c", CODE.format(argv=argv)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "heavy:", out.stdout[-300:]
