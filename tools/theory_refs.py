#!/usr/bin/env python3
"""References to the project's theory document, docs/theory.md.

The code and docs cite `theory.md §N.M`. Earlier they cited a design note that lived outside
the repository; this script rewrites such references and checks that every cited section
exists as a heading of docs/theory.md (`## N ` or `### N.M `).

    python3 tools/theory_refs.py          # check: list bad references, exit 1 if any
    python3 tools/theory_refs.py --fix    # rewrite references to out-of-repo notes, then check

The rewrite works on bytes, so files in any ASCII-compatible encoding keep their encoding.
It is idempotent: rerun it after a merge. framework/tests/theory_references.rs performs the
same check in `cargo test`.
"""

import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKIP_DIRS = {".git", "target"}
FIX_EXTENSIONS = (".rs", ".md", ".toml", ".py", ".sh")

# Spelled in two pieces so that this file does not itself mention the old name.
OLD = "math" + ".md"

# Exact rewrites first (sentences whose meaning changes with the target), then the generic one.
EXACT = [
    ("see `docs/" + OLD + "` of the\n//! design notes for every equation)",
     "see `docs/theory.md` for every\n//! equation and its derivation)"),
    ("The margin is `ε w̲` rather than " + OLD + "'s `ε`:",
     "The margin is `ε w̲` rather than a fixed `ε`:"),
    ("`iterations_inner = 300`, `iterations = 1000`, `iterations_outer = 30`; " + OLD + "'s\n"
     "//! `1e-3` and `[1e-4, 10]` differ from that file and are not used).",
     "`iterations_inner = 300`, `iterations = 1000`, `iterations_outer = 30`; the `1e-3` and\n"
     "//! `[1e-4, 10]` of an earlier design note differ from that file and are not used)."),
    ("this is `[0.25, 4]`, as " + OLD + " states.", "this is `[0.25, 4]`, as theory.md §4.4 states."),
    ("/// Which bound forms the certificate relies on (" + OLD + " tags; `[DER]` means derived for cl1,\n"
     "/// not the paper's unpublished statement).",
     "/// Which bound forms the certificate relies on (`[SRC]`: from the named publication; `[DER]`:\n"
     "/// derived for cl1 in theory.md, not the paper's unpublished statement)."),
    ("/// " + OLD + " §6.2 writes the full-state `sup‖f̄‖ + sup‖B‖(…)`, which is also valid but, for",
     "/// The full-state form `sup‖f̄‖ + sup‖B‖(…)` (theory.md §6.2) is also valid but, for"),
    # Notes that never were in the repository: cite an in-repo document or drop the reference.
    ("dispatch (design.md §6).", "dispatch (README.md, \"Set up and run\")."),
    (" (deps.md §7).", "."),
    ("before anything runs (design.md §5).", "before anything runs (README.md, \"World files\")."),
    ("serde types (design.md §5).", "serde types (README.md, \"World files\")."),
    ("clearance queries (design.md §4–5).", "clearance queries (README.md, \"World files\")."),
    ("closed set of shapes (design.md §5; parry's", "closed set of shapes (README.md, \"World files\"; parry's"),
    ("(argmin's `Observe` habit, style.md §12)", "(argmin's `Observe` habit)"),
    ("into a directory (design.md §7):", "into a directory (README.md, \"Set up and run\"):"),
    ("The results of `cl1 run` (design.md §7):", "The results of `cl1 run` (README.md, \"Set up and run\"):"),
    ("(seed §4; design.md §6–7)", "(seed §4; README.md, \"Set up and run\")"),
    ("(deps.md §2, " + OLD + " §4.3)", "(theory.md §4.3)"),
    ("does not cross a dynamically loaded library\n//! (deps.md §5). So",
     "does not cross a dynamically loaded\n//! library. So"),
    ("Rules (style.md, \"Runtime plugins: the sharp edge\"):", "Rules (docs/writing_plugins.md):"),
]

SECTION = re.compile(r"§(\d+(?:\.\d+)*)(?:\s*[–-]\s*(\d+(?:\.\d+)*))?")


def walk(extensions=None):
    for dirpath, dirnames, filenames in os.walk(ROOT):
        # `/out/` is the default output directory (git-ignored), not the repository's.
        dirnames[:] = sorted(
            d for d in dirnames
            if d not in SKIP_DIRS and not (d == "out" and os.path.exists(os.path.join(dirpath, "Cargo.lock")))
        )
        for name in sorted(filenames):
            if extensions and not name.endswith(extensions):
                continue
            path = os.path.join(dirpath, name)
            try:
                with open(path, "rb") as f:
                    data = f.read()
            except OSError:
                continue
            if b"\0" in data:
                continue
            yield path, data


def fix():
    files = count = 0
    for path, data in walk(FIX_EXTENSIONS):
        if os.path.abspath(path) == os.path.abspath(__file__):
            continue  # its own replacement table would rewrite itself
        new = data
        n = 0
        for old, repl in EXACT:
            o, r = old.encode(), repl.encode()
            n += new.count(o)
            new = new.replace(o, r)
        for old, repl in (("docs/" + OLD, "docs/theory.md"), (OLD, "theory.md")):
            o, r = old.encode(), repl.encode()
            n += new.count(o)
            new = new.replace(o, r)
        if new != data:
            with open(path, "wb") as f:
                f.write(new)
            files += 1
            count += n
            print(f"rewrote {n:3} in {os.path.relpath(path, ROOT)}")
    print(f"{count} references rewritten in {files} files")


def headings(text):
    found = set()
    for line in text.splitlines():
        m = re.match(r"^(#{2,3}) (\d+(?:\.\d+)?) ", line)
        if m:
            found.add(m.group(2))
    return found


def references(line):
    """Section numbers cited by a line: every § after its first mention of theory.md, except
    those right after another document's name (`seed §3`, `README.md §…`)."""
    start = line.find("theory.md")
    if start < 0:
        return []
    out = []
    for m in SECTION.finditer(line, start):
        before = line[max(start, m.start() - 14):m.start()]
        if "seed" in before or re.search(r"\w\.md\W*$", before) and not before.rstrip().endswith("theory.md"):
            continue
        out.extend(g for g in m.groups() if g)
    return out


def check():
    with open(os.path.join(ROOT, "docs", "theory.md"), encoding="utf-8") as f:
        theory = f.read()
    have = headings(theory)
    bad = []
    refs = 0
    for path, data in walk():
        text = data.decode("utf-8", errors="replace")
        rel = os.path.relpath(path, ROOT)
        for no, line in enumerate(text.splitlines(), 1):
            if OLD in line:
                bad.append(f"{rel}:{no}: mentions {OLD}")
            secs = references(line)
            if rel == os.path.join("docs", "theory.md"):
                secs = [g for m in SECTION.finditer(line) for g in m.groups() if g]
            for s in secs:
                refs += 1
                if s not in have:
                    bad.append(f"{rel}:{no}: §{s} is not a heading of docs/theory.md")
    for b in bad:
        print(b)
    print(f"{refs} section references checked, {len(bad)} problems")
    return not bad


if __name__ == "__main__":
    if "--fix" in sys.argv[1:]:
        fix()
    sys.exit(0 if check() else 1)
