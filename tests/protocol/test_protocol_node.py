"""The JavaScript decoder passes its node tests against the same committed vectors."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_node_decoder_tests_pass() -> None:
    node = shutil.which("node")
    assert node is not None, "node must be on PATH"
    result = subprocess.run([node, "--test", "clients/web/test/"], cwd=ROOT, capture_output=True,
                            text=True, timeout=120, check=False)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    passed = re.search(r"^# pass (\d+)$", output, re.MULTILINE)
    failed = re.search(r"^# fail (\d+)$", output, re.MULTILINE)
    assert passed and failed, output
    assert int(failed.group(1)) == 0
    assert int(passed.group(1)) >= 40, output  # the vectors really ran, not an empty suite
