"""What the Python API tests (test_api*.py) share: where the build, the CLI and the shipped
model are (ctest `python_api` sets SPVLOC_BUILD_DIR and SPVLOC_SOURCE_DIR), running the CLI,
and a result without its timing."""
import os
import subprocess
from pathlib import Path

BUILD = Path(os.environ.get("SPVLOC_BUILD_DIR", "build"))
SOURCE = Path(os.environ.get("SPVLOC_SOURCE_DIR", Path(__file__).resolve().parents[2]))
CLI = BUILD / "bin" / "spvloc"
MODEL = SOURCE / "models" / "spvloc-mini.safetensors"


def run_cli(*args) -> str:
    """The stdout of `spvloc ARGS`, which must succeed."""
    out = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


def without_timing(result: dict) -> dict:
    """The result without what differs between two runs: the timing."""
    return {k: v for k, v in result.items() if k != "timing_ms"}
