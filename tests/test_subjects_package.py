"""`study.subjects` loads its names on first use (issue 13): each is its module's object, and
importing one module of the package does not import the others."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import study.subjects as subjects


def test_every_name_of_the_package_is_its_modules_object() -> None:
    assert set(subjects.__all__) == set(subjects._SOURCE)
    for name, module in subjects._SOURCE.items():
        assert getattr(subjects, name) is getattr(importlib.import_module(f"study.subjects.{module}"), name)
    assert set(subjects.__all__) <= set(dir(subjects))


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="nosuch"):
        subjects.nosuch  # noqa: B018


def _loaded(code: str) -> bool:
    probe = f"import sys\n{code}\nprint('study.subjects.subject' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return out.stdout.strip() == "True"


def test_a_module_of_the_package_imports_no_subject_model() -> None:
    assert not _loaded("import study.subjects.cohort\nfrom study.subjects import path_table")


def test_a_name_of_the_subject_model_imports_it() -> None:
    """The check above can fail."""
    assert _loaded("from study.subjects import Subject")
