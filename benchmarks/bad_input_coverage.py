"""How many test cases feed bad input and assert a refusal, by error class and by test file.

A test case counts (parametrised cases one by one, both tiers) when its test function's body
asserts a refusal: `pytest.raises(...)` or a CLI error exit (`returncode == 2`, `== 3`,
`!= 0`). Run from the repository's root: `python benchmarks/bad_input_coverage.py`.
"""

import ast
import collections
import pathlib
import re
import subprocess
import sys


def collected_cases() -> collections.Counter:
    """(test file, function name) -> number of collected cases, over both tiers."""
    listing = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", "", "-p",
         "no:cacheprovider"], capture_output=True, text=True, check=True).stdout
    cases = collections.Counter()
    for line in listing.splitlines():
        if "::" in line:
            path, rest = line.split("::", 1)
            cases[(path, rest.split("[")[0])] += 1
    return cases


def refusals(source: str) -> set:
    raised = {name.split(".")[-1]
              for name in re.findall(r"pytest\.raises\(\(?\s*([A-Za-z_.]+)", source)}
    if re.search(r"returncode (== [23]|!= 0)", source):
        raised.add("CLI error exit")
    return raised


def main():
    by_class, tests_by_class, by_file = collections.Counter(), collections.Counter(), \
        collections.Counter()
    sources = {}
    for (path, name), count in collected_cases().items():
        text = sources.setdefault(path, pathlib.Path(path).read_text())
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef) and node.name == name:
                raised = refusals(ast.get_source_segment(text, node))
                for error in raised:
                    by_class[error] += count
                    tests_by_class[error] += 1
                if raised:
                    by_file[path] += count
                break
    print("by error class (a case asserting two classes counts under both):")
    for error, count in by_class.most_common():
        print(f"  {error:24s} {count:4d} cases in {tests_by_class[error]:3d} tests")
    print(f"by test file ({sum(by_file.values())} cases in all):")
    for path, count in by_file.most_common():
        print(f"  {path:45s} {count:4d}")


if __name__ == "__main__":
    main()
