#!/usr/bin/env python3
"""The ctest tests a run selects and the CMake targets they need, from a configured build
that need not be built yet: CI's sanitizer and cross builds compile only the programs their
runs start, not those of the tests they leave out.

    scripts/ctest_targets.py BUILD_DIR [--emulated] [--fixtures F,...] [CTEST_SELECTION...]

CTEST_SELECTION: ctest's own options (-L, -LE, -R, -E). --emulated keeps only the tests run
by the cross build's emulator (CMAKE_CROSSCOMPILING_EMULATOR); --fixtures keeps only the
tests whose FIXTURES_REQUIRED are all in the list. Prints two lines: the selected tests'
names joined by | (for ctest -R "^(...)$"), and the targets to build: every program of
BUILD_DIR/bin that a selected test or the setup test of a fixture it needs starts, or
passes as an argument (lwit-run to the Python checks). Exits 1 when nothing is selected."""
import json
import re
import subprocess
import sys
from pathlib import Path

# One argument of add_test(...) in a CTestTestfile.cmake: "quoted" or [=[bracketed]=].
ARG = re.compile(r'"((?:[^"\\]|\\.)*)"|\[(=*)\[(.*?)\]\2\]|([^\s()"]+)', re.S)


def test_commands(build):
    """{test name: [command, args...]} of every add_test in the build's CTestTestfiles."""
    commands = {}
    for f in build.rglob("CTestTestfile.cmake"):
        for m in re.finditer(r"^add_test\((.*)\)\s*$", f.read_text(), re.M):
            args = [a[0] or a[2] or a[3] for a in ARG.findall(m.group(1))]
            commands[args[0]] = args[1:]
    return commands


def shown_tests(build, selection):
    """ctest's JSON list of the tests a selection runs, each with its properties as a dict."""
    out = subprocess.run(["ctest", "--show-only=json-v1", *selection], cwd=build, check=True,
                         capture_output=True, text=True).stdout
    return {t["name"]: {p["name"]: p["value"] for p in t.get("properties", [])}
            for t in json.loads(out)["tests"]}


def main(argv):
    args = argv[1:]
    if not args:
        sys.stderr.write(__doc__)
        return 2
    build = Path(args.pop(0)).resolve()
    emulated, fixtures = False, None
    while args and args[0] in ("--emulated", "--fixtures"):
        if args.pop(0) == "--emulated":
            emulated = True
        else:
            fixtures = set(args.pop(0).split(","))
    selected, every = shown_tests(build, args), shown_tests(build, [])
    commands = test_commands(build)
    names = []
    for name, p in selected.items():
        command = commands[name]
        if emulated and not ("qemu" in Path(command[0]).name and any(
                Path(a).parent == build / "bin" for a in command[1:])):
            continue
        if fixtures is not None and not set(p.get("FIXTURES_REQUIRED", [])) <= fixtures:
            continue
        names.append(name)
    if not names:
        sys.stderr.write(f"ctest_targets: no test selected in {build} by {' '.join(args)}\n")
        return 1
    # ctest also runs the setup tests of the fixtures the selected tests require.
    needed = {f for n in names for f in selected[n].get("FIXTURES_REQUIRED", [])}
    setups = [n for n, p in every.items() if needed & set(p.get("FIXTURES_SETUP", []))]
    bin_dir = build / "bin"
    targets = sorted({Path(a).name for n in names + setups for a in commands[n]
                      if Path(a).parent == bin_dir})
    print("|".join(names))
    print(" ".join(targets))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
