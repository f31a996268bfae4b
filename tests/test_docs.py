"""The documentation site builds with warnings as errors (mkdocs build --strict): the
scenario key reference, CLI help and sweep template are generated from the code by
docs/hooks.py, which warns about any key left without a doc; mkdocstrings renders the
API reference from the docstrings."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_docs_build_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    # not -q: mkdocs counts the warnings strict mode refuses only at the level it logs
    p = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d",
                        str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert p.returncode == 0, p.stdout + p.stderr
    assert "WARNING" not in p.stdout + p.stderr, p.stdout + p.stderr
    keys = (tmp_path / "site" / "scenarios" / "index.html").read_text()
    for key in ("output_every", "tissue_frames", "mode_tol", "from_contact", "omega_hat"):
        assert f"<code>{key}</code>" in keys, key
    assert (tmp_path / "site" / "figures" / "diffusion_study.png").is_file()


def test_docs_and_readme_stand_alone():
    """Users who clone the project have neither the steering folder nor the paper's files
    beside it: nothing may point there."""
    for f in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        text = f.read_text()
        assert "/work/" not in text and "../shared" not in text and "shared/" not in text, f
