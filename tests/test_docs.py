"""The README and the docs pages: short, the commands CI runs, and no dead links."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "config/README.md"]


def test_readme_is_short_and_starts_with_the_two_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    block = text.split("```bash\n", 1)[1].split("```", 1)[0].splitlines()
    assert block[0] == "# main job" and block[2] == "# tests"
    assert "snakemake --cores 2" in block[1]
    ci = (ROOT / ".ci/run").read_text()
    (cmd,) = re.findall(r"^cmd='(.*)'$", ci, flags=re.M)
    assert block[3] == cmd  # what CI runs is what the README says


def test_every_relative_link_points_to_a_file():
    dead = []
    for page in PAGES:
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target:
                continue
            if not (page.parent / target).exists():
                dead.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not dead, dead
