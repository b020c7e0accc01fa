"""The suite's own layout: pytest imports test modules by their file name, so two with one name collide."""

from collections import Counter
from pathlib import Path


def test_no_two_test_modules_share_a_file_name():
    names = Counter(path.name for path in Path(__file__).parent.rglob("test_*.py"))
    assert not [name for name, count in names.items() if count > 1]
