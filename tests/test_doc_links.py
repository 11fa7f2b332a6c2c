"""Every relative link in the project's Markdown points at a file that exists, and a link to a
heading (``file.md#anchor``) at a heading that exists (GitHub's anchors: lower case, spaces to
hyphens, punctuation dropped)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".venv", "node_modules", "runs", ".git", "build", "dist"}
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def markdown_files() -> list[Path]:
    return [p for p in sorted(ROOT.rglob("*.md"))
            if not SKIP.intersection(p.relative_to(ROOT).parts)]


def anchors(path: Path) -> set[str]:
    """GitHub's anchors of a Markdown file's headings (outside fenced code)."""
    out, fenced = set(), False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
        if fenced or not line.startswith("#"):
            continue
        text = line.lstrip("#").strip().lower()
        text = re.sub(r"[^\w\- ]", "", text)
        out.add(text.replace(" ", "-"))
    return out


def test_anchor_rule():
    # GitHub's rule on two of the project's own headings
    assert re.sub(r"[^\w\- ]", "", "the dragonfly's looks").replace(" ", "-") == \
        "the-dragonflys-looks"


def test_relative_links_resolve():
    broken = []
    for md in markdown_files():
        fenced = False
        for n, line in enumerate(md.read_text(encoding="utf-8").splitlines(), 1):
            if line.startswith("```"):
                fenced = not fenced
            if fenced:
                continue
            for target in LINK.findall(line):
                if re.match(r"^[a-z]+:", target):  # http:, https:, mailto:
                    continue
                file, _, anchor = target.partition("#")
                dest = md if not file else (md.parent / file).resolve()
                where = f"{md.relative_to(ROOT)}:{n}: {target}"
                if not dest.exists():
                    broken.append(f"{where} (no such file)")
                elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                    broken.append(f"{where} (no such heading)")
    assert not broken, "\n".join(broken)
