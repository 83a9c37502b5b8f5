import pytest

import grainlink as gl


@pytest.fixture
def paper_sample():
    """The paper's intact 33-disc sample (MODEL.md §7)."""
    return gl.samples.delenne2002()
