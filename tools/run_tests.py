#!/usr/bin/env python3
"""`make test`: ruff, every pytest suite, the firmware tests and every rostest; one closing `N passed, N failed` line.

Each stage's own result decides (pytest's junit XML, the firmware script's summary line, catkin_test_results),
so a failing test always fails the run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"


def run(cmd: list[str] | str, **kw) -> subprocess.CompletedProcess:
    print(f"[test] $ {cmd if isinstance(cmd, str) else ' '.join(cmd)}", flush=True)
    return subprocess.run(cmd, cwd=ROOT, text=True, shell=isinstance(cmd, str), **kw)


def ruff() -> tuple[int, int]:
    ok = run([sys.executable, "-m", "ruff", "check", "."]).returncode == 0
    return (1, 0) if ok else (0, 1)


def pytest_suites() -> tuple[int, int]:
    report = BUILD / "apes-pytest.xml"
    report.unlink(missing_ok=True)
    proc = run([sys.executable, "-m", "pytest", "-q", "-rs", f"--junitxml={report}"])
    if proc.returncode == 5:  # no tests collected
        return 0, 0
    if not report.exists():
        return 0, 1
    suite = ET.parse(report).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    total, skipped = int(suite.get("tests", 0)), int(suite.get("skipped", 0))
    # A skipped test proves nothing: say how many and why, so that a machine missing something shows it.
    print(f"[test] pytest: {skipped} skipped", flush=True)
    for case in suite.iter("testcase"):
        for skip in case.findall("skipped"):
            print(f"[test]   skipped {case.get('classname')}.{case.get('name')}: {skip.get('message')}", flush=True)
    bad = int(suite.get("failures", 0)) + int(suite.get("errors", 0))
    if proc.returncode not in (0, 1):  # interrupted or internal error: count it even if the XML looks clean
        bad = max(bad, 1)
    return total - skipped - bad, bad


def firmware() -> tuple[int, int]:
    script = ROOT / "firmware" / "arduino_pantilt" / "test.sh"
    if not script.exists():
        return 0, 0
    proc = run(["bash", str(script)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    print(proc.stdout, end="")
    m = re.findall(r"^firmware: (\d+) passed, (\d+) failed\s*$", proc.stdout, re.M)
    if not m:
        return 0, 1
    passed, failed = int(m[-1][0]), int(m[-1][1])
    if proc.returncode != 0 and failed == 0:
        failed = 1
    return passed, failed


def print_failures(report: Path, suites: list) -> None:
    """What failed and why, so that a CI log names the assertion rather than only a count."""
    for suite in suites:
        for case in suite.iter("testcase"):
            for bad in [*case.findall("failure"), *case.findall("error")]:
                text = (bad.get("message") or "") + "\n" + (bad.text or "")
                lines = [ln for ln in text.strip().splitlines() if ln.strip()][-15:]
                print(f"[test] FAILED {report.parent.name}/{case.get('classname')}.{case.get('name')}:", flush=True)
                for ln in lines:
                    print(f"[test]   {ln}", flush=True)


def rostests() -> tuple[int, int]:
    """rostests through catkin; each unit test counts once (rosunit-*.xml), a launch that failed counts as failed."""
    results = BUILD / "test_results"
    shutil.rmtree(results, ignore_errors=True)
    run("catkin_make run_tests -j1 -DPYTHON_EXECUTABLE=" + str(ROOT / ".venv" / "bin" / "python") + " >>build.log 2>&1")
    if not results.exists():
        return 0, 1
    proc = run(["catkin_test_results", str(results), "--all"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    print(proc.stdout, end="")
    passed = failed = 0
    for report in sorted(results.rglob("*.xml")):
        root = ET.parse(report).getroot()
        suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
        bad = sum(int(s.get("failures", 0)) + int(s.get("errors", 0)) for s in suites)
        if bad:
            print_failures(report, suites)
        if report.name.startswith("rosunit-"):
            total = sum(int(s.get("tests", 0)) - int(s.get("skipped", 0) or 0) for s in suites)
            passed += total - bad
            failed += bad
        elif bad:  # the launch itself failed (node crashed, test never reported)
            failed += 1
    if proc.returncode != 0 and failed == 0:
        failed = 1
    return passed, failed


def main() -> int:
    os.environ.setdefault("ROS_HOSTNAME", "localhost")
    stages = {"ruff": ruff, "pytest": pytest_suites, "firmware": firmware, "rostest": rostests}
    only = sys.argv[1:] or list(stages)
    unknown = [s for s in only if s not in stages]
    if unknown:
        print(f"usage: run_tests.py [{'|'.join(stages)} ...]; unknown stage: {unknown[0]}", file=sys.stderr)
        return 2
    totals = {}
    for name in only:
        totals[name] = stages[name]()
        print(f"[test] {name}: {totals[name][0]} passed, {totals[name][1]} failed", flush=True)
    passed = sum(p for p, _ in totals.values())
    failed = sum(f for _, f in totals.values())
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or passed == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
