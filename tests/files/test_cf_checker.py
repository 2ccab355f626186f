"""The IOOS compliance checker (``cf:1.10``) finds no error in stabmap's files.

``compliance-checker`` is in the ``test`` extra and works offline (it bundles
the CF standard-name table and UDUNITS through cf-units).  Its high-priority
findings are the CF "must" rules: any one fails the test.  Medium and low
findings (recommendations) are not failures.  Without the checker installed
the test is skipped; ``test_cf_rules.py`` checks the same rules without it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests.files.conftest import CASE_NAMES

runner = pytest.importorskip("compliance_checker.runner")


@pytest.mark.parametrize("name", CASE_NAMES)
def test_compliance_checker_finds_no_error(results: dict[str, Path], name: str,
                                           tmp_path: Path) -> None:
    netcdf = tmp_path / f"{name}.nc"  # the checker picks its reader by the suffix
    shutil.copyfile(results[name], netcdf)
    report = tmp_path / "report.json"
    runner.CheckSuite.load_all_available_checkers()
    runner.ComplianceChecker.run_checker(str(netcdf), ["cf:1.10"], 0, "normal",
                                         output_filename=str(report), output_format="json")
    findings = json.loads(report.read_text())
    errors = [f"{result['name']}: {'; '.join(result['msgs'])}"
              for checker in findings.values()
              for result in checker.get("high_priorities", [])
              if result["value"][0] < result["value"][1]]
    assert not errors, "\n".join(errors)
