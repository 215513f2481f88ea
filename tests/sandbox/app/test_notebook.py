"""The tutorial notebook runs from top to bottom, so it never goes stale."""

from __future__ import annotations

import pytest

from tests.helpers import EXAMPLES

nbformat = pytest.importorskip("nbformat", reason="the test extra installs nbformat")
nbclient = pytest.importorskip("nbclient", reason="the test extra installs nbclient")


def test_the_tutorial_notebook_executes(tmp_path) -> None:  # type: ignore[no-untyped-def]
    nb = nbformat.read(EXAMPLES / "tutorial.ipynb", as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 3  # the line-scan images, the scores, the Riemann problem drawn inline
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "yield loss" in text and "('shock', -21.59)" in text
    assert not list(tmp_path.iterdir())  # nothing written unless asked
