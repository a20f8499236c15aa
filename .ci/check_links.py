#!/usr/bin/env python3
"""Every relative link in the repository's Markdown files resolves: the file exists and, for `#anchor`,
a heading of that file has that anchor (GitHub's rule). Prints one line per broken link; exit 1 if any."""
import re
import subprocess
import sys
from pathlib import Path

root = Path(__file__).resolve().parent.parent
files = subprocess.run(["git", "ls-files", "*.md"], cwd=root, capture_output=True, text=True, check=True).stdout.split()
link = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")


def anchors(path: Path) -> set:
    """GitHub's heading anchors: lower case, punctuation but hyphens dropped, spaces to hyphens, repeats numbered."""
    seen, out, fence = {}, set(), False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fence = not fence
        if fence or not re.match(r"#{1,6} ", line):
            continue
        text = re.sub(r"`([^`]*)`", r"\1", line.lstrip("#").strip())
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
        slug = re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


broken = 0
for name in files:
    path = root / name
    text = path.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    for match in link.finditer(text):
        target = match.group(1) or match.group(2)
        if re.match(r"[a-z]+:", target):
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        if not dest.exists():
            print(f"{name}: broken link {target}: no such file")
            broken += 1
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            print(f"{name}: broken link {target}: no heading with that anchor")
            broken += 1
sys.exit(1 if broken else 0)
