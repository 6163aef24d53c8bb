"""The core never imports textual: only labrig/tui may."""
import pkgutil
import subprocess
import sys

import labrig


def test_core_modules_do_not_import_textual():
    names = [m.name for m in pkgutil.walk_packages(labrig.__path__, "labrig.")
             if not m.name.startswith("labrig.tui")]
    assert len(names) > 40
    code = ("import importlib, sys\n"
            f"for n in {names!r}:\n"
            "    importlib.import_module(n)\n"
            "bad = sorted(m for m in sys.modules if m == 'textual' or m.startswith('textual.'))\n"
            "print(','.join(bad))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "", f"core modules import textual: {p.stdout}"
