"""The README and docs/ link only to what exists (no binary needed).

- Every relative Markdown link in README.md, docs/*.md and python/README.md
  points to an existing file or folder, and its `#anchor`, if any, to a
  heading of that file under GitHub's anchor rules (lower case,
  punctuation dropped, spaces to hyphens, `-1`, `-2` … for repeats).
- The layout map (docs/layout.md, section "Layout") names only paths that
  exist: every entry of its first column, and the `name.rs:` / `name/:`
  sub-entries of its descriptions, relative to their entry.

A checker that checks nothing would pass too, so the checker itself is
tested on made-up text first.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FILES = [ROOT / "README.md", ROOT / "python" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~)")


def prose_lines(text: str):
    """(line number, line) outside fenced code blocks, inline code removed."""
    fenced = False
    for n, line in enumerate(text.split("\n"), 1):
        if FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if not fenced:
            yield n, re.sub(r"`[^`]*`", "", line)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text."""
    h = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # links: their text
    h = re.sub(r"<[^>]+>", "", h)  # inline HTML tags
    h = h.strip().lower()
    h = re.sub(r"[^\w\- ]", "", h)  # punctuation (backticks, dots, colons …); _ stays
    return h.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """Every heading anchor of a Markdown text, repeats numbered as GitHub does."""
    seen: dict[str, int] = {}
    out = set()
    fenced = False
    for line in text.split("\n"):
        if FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        m = re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
        if fenced or not m:
            continue
        s = slug(m.group(2))
        k = seen.get(s, 0)
        seen[s] = k + 1
        out.add(s if k == 0 else f"{s}-{k}")
    # Explicit HTML anchors.
    out.update(re.findall(r'<a\s+(?:name|id)="([^"]+)"', text))
    return out


def broken_links(path: Path) -> list[str]:
    """The links of `path` that point nowhere, as `file:line: link (why)`."""
    text = path.read_text()
    bad = []
    for n, line in prose_lines(text):
        for target in LINK.findall(line):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            file_part, _, anchor = target.partition("#")
            dest = path if not file_part else (path.parent / file_part).resolve()
            where = f"{path.relative_to(ROOT)}:{n}: {target}"
            if not dest.exists():
                bad.append(f"{where} (no such file)")
                continue
            if anchor:
                if dest.is_dir() or dest.suffix != ".md":
                    bad.append(f"{where} (an anchor into a file that is not Markdown)")
                elif anchor not in anchors(dest.read_text()):
                    bad.append(f"{where} (no heading with that anchor)")
    return bad


def layout_paths(text: str) -> list[str]:
    """The paths the layout map's code block names."""
    sec = ("\n" + text).split("\n## Layout\n", 1)[1]
    block = sec.split("```", 2)[1]
    paths, entry = [], ""
    for line in block.split("\n")[1:]:
        if not line.strip():
            continue
        if not line.startswith(" "):
            first = line.split()[0].rstrip(",")
            entries = [first]
            # "src/main.rs, cli/": more entries beside the first, relative to it
            m = re.match(r"^(\S+),\s+(\S+/)\s", line + " ")
            if m:
                entries.append(Path(m.group(1)).parent.as_posix() + "/" + m.group(2))
            paths += entries
            entry = first if first.endswith("/") else str(Path(first).parent) + "/"
        for sub in re.findall(r"(?:^|[\s;(])([\w.-]+(?:\.rs|\.toml|\.py|\.sh|/)):", line):
            paths.append(entry + sub)
    return paths


def test_the_checker_finds_what_is_broken(tmp_path):
    global ROOT
    (tmp_path / "a.md").write_text(
        "# Top\n\n## `.tlog`: MAVLink traffic\n\n## Ports (PX4 SITL convention)\n\n## Ports (PX4 SITL convention)\n"
        "## truth_csv and more\n"
        "[ok](#tlog-mavlink-traffic) [ok](#ports-px4-sitl-convention-1) [ok](b.md#b-heading) [ok](#truth_csv-and-more)\n"
        "[bad](#nothing) [bad](c.md) [bad](b.md#missing) [ok](https://example.com/x.md)\n"
        "`[code](nowhere.md)`\n```\n[fenced](nowhere.md)\n```\n")
    (tmp_path / "b.md").write_text("## B heading\n")
    old, ROOT = ROOT, tmp_path
    try:
        bad = broken_links(tmp_path / "a.md")
    finally:
        ROOT = old
    assert [b.split(": ", 1)[1] for b in bad] == [
        "#nothing (no heading with that anchor)", "c.md (no such file)",
        "b.md#missing (no heading with that anchor)"], bad
    block = "## Layout\n\n```\nsrc/main.rs, cli/   x\nsrc/vehicle/        agent/: modes; body.rs: bodies\n```\n"
    assert layout_paths(block) == ["src/main.rs", "src/cli/", "src/vehicle/", "src/vehicle/agent/", "src/vehicle/body.rs"]


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_points_to_a_file_and_heading_that_exist(path):
    bad = broken_links(path)
    assert not bad, "broken links:\n" + "\n".join(bad)


def test_the_layout_names_only_paths_that_exist():
    paths = layout_paths((ROOT / "docs" / "layout.md").read_text())
    assert len(paths) > 20, paths
    missing = [p for p in paths if not (ROOT / p).exists()]
    assert not missing, f"docs/layout.md names paths that do not exist: {missing}"


def test_the_layout_covers_every_top_level_source_module():
    text = (ROOT / "docs" / "layout.md").read_text()
    named = set(layout_paths(text))
    missing = [p.name for p in (ROOT / "src").iterdir()
               if p.name not in ("lib.rs",) and f"src/{p.name}{'/' if p.is_dir() else ''}" not in named]
    assert not missing, f"docs/layout.md does not list src/ entries {missing}"
