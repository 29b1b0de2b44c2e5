"""tests/README.md finds a module's tests: it must be the table module_map.py builds."""

from module_map import REPO, table


def test_the_module_map_is_current():
    assert (REPO / "tests" / "README.md").read_text() == table(), (
        "regenerate it: python tests/module_map.py > tests/README.md")
