"""The run cache's code version: what a run executes, not how its source reads."""
from fem_vs_lattice.store import _result_modules, code_text


def test_docstrings_and_comments_do_not_change_the_code_version_but_code_does():
    plain = "import os\n\n\ndef f(x):\n    return x + 1\n"
    documented = ('"""Module."""\nimport os\n\n\ndef f(x):\n    """Add one."""\n'
                  "    # the reason\n    return x + 1  # and more\n")
    assert code_text(plain) == code_text(documented)
    assert code_text(plain) != code_text(plain.replace("x + 1", "x + 2"))
    # a function whose body is only a docstring still parses to a function
    assert code_text('def g():\n    """Nothing."""\n') == code_text("def g():\n    pass\n")


def test_the_path_driver_is_part_of_the_code_version_and_the_report_is_not():
    names = {f.replace("\\", "/").split("fem_vs_lattice/", 1)[1] for f in _result_modules()}
    assert {"paths/continuation.py", "paths/fem_indentation.py", "scenes/jkr.py",
            "physics/adhesion.py"} <= names
    assert not any(n.startswith(("report/", "studies/")) or "/" not in n for n in names)
