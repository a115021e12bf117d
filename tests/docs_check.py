#!/usr/bin/env python3
"""Checks the README and the book in docs/:

- every relative link and image in README.md and docs/**/*.md points to
  an existing file, and a link's #anchor to a heading of that file;
- README.md has at most 250 lines and starts with its two commands (the
  first code block, byte for byte);
- every page named in docs/SUMMARY.md exists.

    python3 tests/docs_check.py

Exits 1 and says what is wrong, file and line, otherwise prints a
one-line summary and exits 0. Standard library only.
"""
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README_MAX_LINES = 250
# The README's first code block, exactly (the commands CI and users
# rely on; change them here and in README.md together).
README_COMMANDS = [
    "cargo run --release -- run rig-config/emulated.toml -o demo-session --rotations 40 --speedup 8 --force && cargo run --release -- analyze demo-session",
    "cargo test --workspace",
]

# [text](target) and ![alt](target); the target ends at the first space
# (an optional "title" may follow) or the closing parenthesis.
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
# <img src="..."> and <a href="..."> in raw HTML.
HTML_LINK = re.compile(r"""<(?:img|a)\b[^>]*?\b(?:src|href)\s*=\s*["']([^"']+)["']""", re.I)
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def slug(heading: str) -> str:
    """The anchor GitHub and mdBook give a heading."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def prose_lines(text: str, blank_code: bool = True):
    """(line number, line) outside fenced code blocks and HTML comments,
    inline code blanked unless `blank_code` is false."""
    fence = None
    in_comment = False
    for number, line in enumerate(text.split("\n"), start=1):
        stripped = line.lstrip()
        if fence is None and (stripped.startswith("```") or stripped.startswith("~~~")):
            fence = stripped[:3]
            continue
        if fence is not None:
            if stripped.startswith(fence):
                fence = None
            continue
        # HTML comments (notes for maintainers) are not rendered.
        if in_comment:
            if "-->" in line:
                in_comment = False
                line = line.split("-->", 1)[1]
            else:
                continue
        line = re.sub(r"<!--.*?-->", "", line)
        if "<!--" in line:
            line = line.split("<!--", 1)[0]
            in_comment = True
        yield number, re.sub(r"`[^`]*`", "", line) if blank_code else line


def anchors(path: Path, cache: dict) -> set:
    if path not in cache:
        found = set()
        counts: dict = {}
        for _, line in prose_lines(path.read_text(encoding="utf-8"), blank_code=False):
            m = HEADING.match(line)
            if m:
                s = slug(m.group(2))
                n = counts.get(s, 0)
                counts[s] = n + 1
                found.add(s if n == 0 else f"{s}-{n}")
        # Explicit anchors: <a id="..."> / <a name="...">.
        for m in re.finditer(r"""<a\s+(?:id|name)\s*=\s*["']([^"']+)["']""", path.read_text(encoding="utf-8")):
            found.add(m.group(1))
        cache[path] = found
    return cache[path]


def is_external(target: str) -> bool:
    return bool(re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I)) or target.startswith("//")


def check_links(path: Path, errors: list, cache: dict) -> int:
    checked = 0
    text = path.read_text(encoding="utf-8")
    for number, line in prose_lines(text):
        targets = [m.group(1) for m in LINK.finditer(line)]
        targets += [m.group(1) for m in HTML_LINK.finditer(line)]
        for target in targets:
            if is_external(target):
                continue
            checked += 1
            where = f"{path.relative_to(ROOT)}:{number}"
            file_part, _, anchor = target.partition("#")
            dest = path if file_part == "" else (path.parent / file_part).resolve()
            if file_part and not dest.exists():
                errors.append(f"{where}: link to {target}: {file_part} does not exist")
                continue
            if ROOT not in dest.parents and dest != ROOT:
                errors.append(f"{where}: link to {target} leaves the repository")
                continue
            if anchor and dest.is_file() and dest.suffix == ".md":
                if anchor not in anchors(dest, cache):
                    errors.append(
                        f"{where}: link to {target}: no heading #{anchor} in {dest.relative_to(ROOT)}"
                    )
    return checked


def check_readme(errors: list) -> int:
    readme = ROOT / "README.md"
    lines = readme.read_text(encoding="utf-8").split("\n")
    if lines and lines[-1] == "":
        lines = lines[:-1]
    if len(lines) > README_MAX_LINES:
        errors.append(f"README.md: {len(lines)} lines, more than {README_MAX_LINES}")
    # The first code block must come before any other content but the title.
    start = next((i for i, l in enumerate(lines) if l.startswith("```")), None)
    if start is None:
        errors.append("README.md: no code block; it must start with the two commands")
        return len(lines)
    before = [l for l in lines[:start] if l.strip() and not l.startswith("# ")]
    if before:
        errors.append(
            f"README.md:{start + 1}: the two commands must come first, after the title only "
            f"(found {before[0]!r} before them)"
        )
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("```")), None)
    block = lines[start + 1 : end] if end is not None else []
    if block != README_COMMANDS:
        errors.append(
            f"README.md:{start + 1}: the first code block must be exactly these two lines:\n    "
            + "\n    ".join(README_COMMANDS)
            + "\n  found:\n    "
            + "\n    ".join(block)
        )
    return len(lines)


def check_summary(errors: list) -> int:
    summary = ROOT / "docs" / "SUMMARY.md"
    if not summary.exists():
        errors.append("docs/SUMMARY.md does not exist")
        return 0
    pages = 0
    for number, line in prose_lines(summary.read_text(encoding="utf-8")):
        for m in LINK.finditer(line):
            target = m.group(1).partition("#")[0]
            if not target or is_external(target):
                continue
            pages += 1
            if not (summary.parent / target).is_file():
                errors.append(f"docs/SUMMARY.md:{number}: page {target} does not exist")
    if pages == 0:
        errors.append("docs/SUMMARY.md names no pages")
    return pages


def main() -> int:
    errors: list = []
    cache: dict = {}
    files = [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))
    links = sum(check_links(f, errors, cache) for f in files)
    readme_lines = check_readme(errors)
    pages = check_summary(errors)
    if errors:
        print(f"docs check: {len(errors)} problem(s):", file=sys.stderr)
        for e in errors:
            print(f"  {e}", file=sys.stderr)
        return 1
    print(
        f"docs check: {links} relative links in {len(files)} files resolve; "
        f"README.md {readme_lines} lines; {pages} pages in docs/SUMMARY.md exist"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
