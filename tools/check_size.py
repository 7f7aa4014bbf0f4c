#!/usr/bin/env python3
"""Check the size limits of the code a reader has to carry: function and file lengths.

Limits (libraries and CLIs: core, config, drivers, tuner, lcm, tools/app, tools/*.cpp, python/;
benchmarks under tools/bench and tests are not counted):
  * no function longer than --max-function lines (default 120);
  * at most --max-over lines' worth of functions over --over lines (default 6 over 80);
  * no core/ source file longer than --max-core-file lines (default 600).
A function's length runs from the first line of its signature to its closing brace. Lambdas and
local classes count as part of the function that holds them.

The scanner is lexical (comments, strings and preprocessor lines stripped, braces matched): a
brace opened at namespace or class scope after a `)` (with qualifiers, an initialiser list or a
trailing return type between) opens a function body; `namespace`, `class`, `struct`, `enum`,
`union`, `extern "C"` and `= {` initialisers open scopes that are not functions.
  python3 tools/check_size.py [REPO_ROOT] [--list N]   (--list: print every function over N lines)
"""
import argparse
import os
import re
import sys

LIB_DIRS = ["core", "config", "drivers", "tuner", "lcm", "tools/app", "python"]
SKIP_DIRS = ["tools/bench", "tests", "build"]


def strip(text):
    """Comments, string and char literals blanked (newlines kept), preprocessor lines emptied."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c == 'R' and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == '_')):
            k = text.find("(", i + 2)
            delim = ")" + text[i + 2:k] + '"'
            j = text.find(delim, k)
            j = n if j < 0 else j + len(delim)
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j
        elif c in "\"'":
            # A digit separator (1'000) is not a char literal.
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum() and text[i - 1].isdigit():
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    lines = "".join(out).split("\n")
    cleaned, cont = [], False
    for ln in lines:
        if cont or ln.lstrip().startswith("#"):
            cont = ln.rstrip().endswith("\\")
            cleaned.append("")
        else:
            cleaned.append(ln)
    return "\n".join(cleaned)


def functions(text):
    """(name, first_line, last_line) of every function body at namespace or class scope."""
    s = strip(text)
    result = []
    stack = []  # 'scope' (namespace/class/extern), 'fn', 'other'
    header_start = 0  # index where the current declaration's text starts
    fn_start_line = fn_name = None
    line = 1
    line_at = []  # no per-index table: count lines incrementally
    i = 0
    n = len(s)
    while i < n:
        c = s[i]
        if c == "\n":
            line += 1
        elif c in ";}" or c == "{":
            in_scope = not stack or stack[-1] == "scope"
            if c == "{":
                if in_scope:
                    header = s[header_start:i]
                    kind = classify(header)
                    if kind == "fn":
                        lead = len(header) - len(header.lstrip())
                        fn_start_line = line - header[lead:].count("\n")
                        fn_name = name_of(header)
                    stack.append(kind)
                else:
                    stack.append("other")
                header_start = i + 1
            elif c == "}":
                if stack:
                    kind = stack.pop()
                    if kind == "fn" and (not stack or stack[-1] == "scope"):
                        result.append((fn_name, fn_start_line, line))
                header_start = i + 1
            else:  # ';'
                if in_scope:
                    header_start = i + 1
        elif c == ":" and (not stack or stack[-1] == "scope"):
            # `public:` / `private:` / `protected:` end a declaration's text.
            head = s[header_start:i].strip()
            if head in ("public", "private", "protected") and not s.startswith("::", i):
                header_start = i + 1
        i += 1
    return result


def classify(header):
    h = " ".join(header.split())
    if not h:
        return "other"
    if re.match(r'^(inline\s+)?namespace\b', h) or re.match(r'^extern\s*""', h):
        return "scope"
    if "(" not in h:
        if re.search(r'\b(class|struct|union)\b', h) and "=" not in h:
            return "scope"
        return "other"  # enum bodies, `= {` initialisers, aggregate members
    # Parentheses present: a function unless the brace follows `=` at top level (an initialiser)
    # or the header is a class with a base list that calls something (rare).
    depth = 0
    for ch in h:
        if ch in "([<":
            depth += 1
        elif ch in ")]>":
            depth = max(0, depth - 1)
        elif ch == "=" and depth == 0:
            return "other"
    if re.match(r'^(template\s*<.*>\s*)?(class|struct|union|enum)\b', h) and not re.search(r'\)\s*(const|noexcept|override|->|:|\{|$)', h):
        return "scope"
    if re.match(r'^(template\s*<.*>\s*)?(class|struct|union)\b[^()]*$', h.split("(")[0]) and h.split("(")[0].count(" ") <= 3 and ":" in h.split("(")[0]:
        return "scope"
    return "fn"


def name_of(header):
    h = " ".join(header.split())
    h = h.split(") :")[0] if ") :" in h else h
    m = re.findall(r'([~A-Za-z_][\w:~<>]*(?:operator\s*[^\s(]+)?)\s*\(', h)
    return m[0] if m else h[:40]


def sources(root):
    for d in LIB_DIRS:
        for base, dirs, files in os.walk(os.path.join(root, d)):
            rel = os.path.relpath(base, root)
            if any(rel == s or rel.startswith(s + os.sep) for s in SKIP_DIRS):
                continue
            for f in sorted(files):
                if f.endswith((".cpp", ".hpp", ".h", ".cc")) and not f.endswith("_t.hpp"):
                    yield os.path.join(rel, f)
    for f in sorted(os.listdir(os.path.join(root, "tools"))):
        if f.endswith(".cpp"):
            yield os.path.join("tools", f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", nargs="?", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    ap.add_argument("--max-function", type=int, default=120)
    ap.add_argument("--over", type=int, default=80)
    ap.add_argument("--max-over", type=int, default=6)
    ap.add_argument("--max-core-file", type=int, default=600)
    ap.add_argument("--list", type=int, default=None, help="print every function longer than this")
    a = ap.parse_args()
    root = os.path.abspath(a.root)
    errors, over = [], []
    for rel in sources(root):
        with open(os.path.join(root, rel), encoding="utf-8", errors="replace") as fh:
            text = fh.read()
        nlines = text.count("\n")
        if rel.startswith("core" + os.sep) and nlines > a.max_core_file:
            errors.append(f"{rel}: {nlines} lines (core/ files at most {a.max_core_file})")
        for name, first, last in functions(text):
            length = last - first + 1
            if a.list is not None and length > a.list:
                print(f"{length:5d}  {rel}:{first}  {name}")
            if length > a.max_function:
                errors.append(f"{rel}:{first}: {name} is {length} lines (at most {a.max_function})")
            if length > a.over:
                over.append(f"{rel}:{first} {name} ({length})")
    if len(over) > a.max_over:
        errors.append(f"{len(over)} functions over {a.over} lines (at most {a.max_over}): " + ", ".join(over))
    for e in errors:
        print("check_size: " + e, file=sys.stderr)
    if not errors:
        print(f"check_size: ok ({len(over)} functions over {a.over} lines, none over {a.max_function})")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
