#!/usr/bin/env python3
"""Checks the shape of the code in src/ that review asks for, and fails (exit 1) naming each breach:

- no file over 800 lines;
- no function over 150 lines (from its `fn` line to its closing brace);
- no import circle between the modules (a module uses another where it names `crate::a::b` or
  `super::b`; a circle is a loop of such uses, each module a file).

Run by scripts/test.sh before the tests. Only the standard library: it reads the text, so it
sees `use` lines and paths in the code, not macros' expansions.
"""
import re
import sys
from pathlib import Path

MAX_FILE_LINES = 800
MAX_FN_LINES = 150

FN = re.compile(r"^\s*(pub(\([a-z]+\))?\s+)?(const\s+)?(unsafe\s+)?fn\s+(\w+)")


def strip(line):
    """The line without its `//` comment and string contents (enough for counting braces)."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return line.split("//", 1)[0]


def long_functions(path, lines):
    out = []
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        # The signature runs to a `{` (the body) or a `;` (no body) outside its brackets.
        brackets, depth, opened, end = 0, 0, False, None
        for j in range(i, len(lines)):
            for ch in strip(lines[j]):
                if not opened:
                    if ch in "([<":
                        brackets += 1
                    elif ch in ")]>":
                        brackets -= 1
                    elif ch == ";" and brackets <= 0:
                        end = j
                        break
                if ch == "{" and (opened or brackets <= 0):
                    depth, opened = depth + 1, True
                elif ch == "}" and opened:
                    depth -= 1
                    if depth == 0:
                        end = j
                        break
            if end is not None:
                break
        if opened and end is not None and end - i + 1 > MAX_FN_LINES:
            out.append(f"{path}:{i + 1}: fn {m.group(5)} is {end - i + 1} lines (at most {MAX_FN_LINES})")
    return out


def module_of(path, src):
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return tuple(parts)


def uses(mod, text, modules):
    """The modules (files) that `mod`'s text names."""
    found = set()
    for m in re.finditer(r"\b(crate|super)((?:::\w+)+)", text):
        base = () if m.group(1) == "crate" else mod[:-1]
        path = base + tuple(m.group(2).strip(":").split("::"))
        # The longest prefix that is a module.
        for k in range(len(path), 0, -1):
            if path[:k] in modules:
                found.add(path[:k])
                break
    # `use crate::hex::{fit::Fitted, pillow}` names modules inside braces too.
    for m in re.finditer(r"\b(crate|super)((?:::\w+)*)::\{([^}]*)\}", text):
        base = (() if m.group(1) == "crate" else mod[:-1]) + tuple(x for x in m.group(2).split("::") if x)
        for item in m.group(3).split(","):
            head = item.strip().split("::")[0].strip()
            if base + (head,) in modules:
                found.add(base + (head,))
    found.discard(mod)
    # A module naming its own parent folder's items is not a use of a sibling.
    return {f for f in found if f != mod[: len(f)]}


def circles(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main():
    root = Path(__file__).resolve().parent.parent
    src = root / "src"
    files = sorted(src.rglob("*.rs"))
    problems = []
    modules = {module_of(p, src): p for p in files}
    graph = {}
    for p in files:
        rel = p.relative_to(root)
        lines = p.read_text().splitlines()
        if len(lines) > MAX_FILE_LINES:
            problems.append(f"{rel}: {len(lines)} lines (at most {MAX_FILE_LINES})")
        problems += long_functions(rel, lines)
        # Tests inside a file may use anything; only the code above them counts.
        code = p.read_text().split("#[cfg(test)]", 1)[0]
        code = "\n".join(strip(l) for l in code.splitlines())
        mod = module_of(p, src)
        # Parents (mod.rs) only declare and re-export their children: not uses.
        graph[mod] = {u for u in uses(mod, code, modules) if not (p.name == "mod.rs" and u[:-1] == mod)}
    # A use of a folder's module (`crate::hex::HexMesh`, re-exported from hex/mesh.rs) is a use
    # of the folder's mod.rs, which the circle search sees as any other module.
    for comp in circles(graph):
        names = ", ".join("::".join(m) or "crate" for m in comp)
        problems.append(f"import circle: {names}")
    for line in problems:
        print(line)
    if problems:
        print(f"{len(problems)} structure problems", file=sys.stderr)
        return 1
    print(f"structure: {len(files)} files, none over {MAX_FILE_LINES} lines, no fn over {MAX_FN_LINES}, no import circle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
