"""core/ is a numerical library: importing it must not pull in the web layer."""
import subprocess
import sys


def test_core_imports_no_web_layer():
    code = ("import sys, core, core.case, core.solver, core.road, core.bridge.plate, core.bridge.imported, "
            "core.bridge.cache; bad = [m for m in ('app', 'fastapi', 'pydantic', 'starlette') if m in sys.modules]; "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"core imported: {proc.stdout.strip()} {proc.stderr[-500:]}"
