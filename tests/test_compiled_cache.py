"""The compiled loop's numba cache follows edits of the files its kernels compile in."""

from __future__ import annotations

import subprocess
import sys
import textwrap

MAIN = """
from numba import njit
import dep
from aafo_bench.compiled_loop import refresh_cache

@njit(cache=True)
def g(x):
    return dep.f(x) + dep.OFFSET

refresh_cache(g, dep.__file__)
print(g(1.0))
"""


def _dep(body: str, offset: float) -> str:
    return textwrap.dedent(f"""
        from numba import njit
        OFFSET = {offset}

        @njit(cache=True)
        def f(x):
            return {body}
        """)


def test_editing_a_callee_in_another_file_recompiles_the_cached_kernel(tmp_path):
    (tmp_path / "main.py").write_text(MAIN)

    def result() -> str:
        out = subprocess.run(
            [sys.executable, "main.py"], cwd=tmp_path, capture_output=True, text=True, check=True
        )
        return out.stdout.strip()

    (tmp_path / "dep.py").write_text(_dep("x + 1.0", 0.0))
    assert result() == "2.0"
    assert result() == "2.0"  # now from the cache
    (tmp_path / "dep.py").write_text(_dep("x + 2.0", 0.0))  # the callee changes
    assert result() == "3.0"
    (tmp_path / "dep.py").write_text(_dep("x + 2.0", 10.0))  # a constant it reads changes
    assert result() == "13.0"
