#!/usr/bin/env python3
"""The manual pages gantryd(1), gantryctl(1) and gantry-sim(1), made from the programs' --help.

Each page has one source: the program's --help text (for gantryctl, also every command's
`gantryctl COMMAND --help`), plus packaging/man/NAME.extra for what --help does not say (the
one-line summary, exit status, files, see also), written in the same layout as --help. The
pages are checked in under packaging/man/ and installed compressed by the package.

  scripts/manpages.py write [--build DIR]   regenerate packaging/man/*.1 from the built programs
  scripts/manpages.py check [--build DIR]   exit 1 (with a diff) when a page differs from them

--bin NAME=PATH names a program's binary instead of its place in the build folder. The page's
version is the project's (CMakeLists.txt), its date the newest entry of packaging/deb/changelog,
so the same sources always give the same page.

The layout of --help that this reads: a "usage:" block (the synopsis), paragraphs, headings
("Options:", one line ending in a colon) and lists of indented lines "  TERM  description", a
term alone on its line when the description follows on deeper-indented lines.
"""

import argparse
import difflib
import email.utils
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAN_DIR = ROOT / "packaging" / "man"
BINARIES = {
    "gantryd": "daemon/gantryd",
    "gantryctl": "daemon/gantryctl/gantryctl",
    "gantry-sim": "sim/gantry-sim",
}
HEADING = re.compile(r"^[A-Za-z][A-Za-z ]*:$")


def project_version():
    text = (ROOT / "CMakeLists.txt").read_text()
    m = re.search(r"project\(\s*gantryd\s+VERSION\s+([0-9.]+)", text)
    if not m:
        sys.exit("manpages: no project(gantryd VERSION ...) in CMakeLists.txt")
    return m.group(1)


def changelog_date():
    for line in (ROOT / "packaging" / "deb" / "changelog").read_text().splitlines():
        if line.startswith(" -- "):
            when = email.utils.parsedate_to_datetime(line.split("  ", 1)[1])
            return when.strftime("%Y-%m-%d")
    sys.exit("manpages: no trailer line ' -- NAME <ADDRESS>  DATE' in packaging/deb/changelog")


def run_help(binary, *args):
    r = subprocess.run([binary, *args, "--help"], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        sys.exit(f"manpages: {binary} {' '.join(args)} --help exited {r.returncode}: {r.stderr}")
    return r.stdout


# ---------------------------------------------------------------- the --help layout


def blocks(text):
    """Splits a help text into blocks: runs of lines without an empty line between them."""
    out, cur = [], []
    for line in text.rstrip("\n").split("\n"):
        if line.strip():
            cur.append(line.rstrip())
        elif cur:
            out.append(cur)
            cur = []
    if cur:
        out.append(cur)
    return out


def indent_of(line):
    return len(line) - len(line.lstrip(" "))


def parse(text):
    """A help text as a list of parts: ("usage", [lines]), ("heading", title),
    ("para", text) and ("list", [(term, description)])."""
    parts = []
    for block in blocks(text):
        i = 0
        if block[0].lower().startswith("usage:"):
            usage = [block[0][len("usage:"):].strip()]
            i = 1
            while i < len(block) and indent_of(block[i]) > 0:
                usage.append(block[i].strip())
                i += 1
            parts.append(("usage", usage))
        while i < len(block):
            line = block[i]
            if indent_of(line) == 0 and HEADING.match(line):
                parts.append(("heading", line[:-1]))
                i += 1
            elif indent_of(line) == 0:
                para = []
                while i < len(block) and indent_of(block[i]) == 0 and not HEADING.match(block[i]):
                    para.append(block[i].strip())
                    i += 1
                parts.append(("para", " ".join(para)))
            else:
                base = indent_of(line)
                items = []
                while i < len(block) and indent_of(block[i]) > 0:
                    row = block[i]
                    if indent_of(row) == base:
                        # The term ends at the first run of two or more spaces.
                        m = re.match(r"((?:\S| (?=\S))+)(?:\s{2,}(.*))?$", row.strip())
                        items.append([m.group(1), (m.group(2) or "").strip()])
                    else:  # a deeper line goes on the description above it
                        items[-1][1] = (items[-1][1] + " " + row.strip()).strip()
                    i += 1
                parts.append(("list", [tuple(x) for x in items]))
    return parts


# ---------------------------------------------------------------- roff


def esc(text):
    """Escapes text for roff: backslashes, option dashes (so they can be copied), a leading dot."""
    text = text.replace("\\", "\\e")
    text = re.sub(r"(?<![\w\\-])(--?)(?=\w)", lambda m: "\\-" * len(m.group(1)), text)
    return text


def line_start(text):
    return "\\&" + text if text[:1] in (".", "'") else text


def term_roff(term):
    """The term of a list item: option names and commands bold, their arguments as given."""
    words = term.split(" ")
    if words[0].startswith("-") or re.fullmatch(r"[a-z][a-z-]*", words[0]):
        return "\\fB" + esc(words[0]) + "\\fR" + (" " + esc(" ".join(words[1:])) if words[1:] else "")
    return esc(term)


def see_also(text):
    return re.sub(r"\b([\w.-]+)\((\d)\)", r"\\fB\1\\fR(\2)", text)


def render_parts(parts, out, top):
    """Appends roff for parts to out. top: headings become sections (.SH), else bold paragraphs."""
    for kind, value in parts:
        if kind == "heading":
            if top:
                out.append(".SH " + value.upper())
            else:
                out.append(".PP\n\\fI" + esc(value) + "\\fR")
        elif kind == "para":
            out.append(".PP\n" + line_start(see_also(esc(value))))
        elif kind == "list":
            for term, desc in value:
                if term.startswith("(") and not desc:  # a note between the items
                    out.append(".IP\n" + line_start(esc(term)))
                else:
                    out.append(".TP\n" + line_start(term_roff(term)))
                    if desc:
                        out.append(line_start(see_also(esc(desc))))
        elif kind == "usage":
            out.append(".nf")
            out.extend(line_start(esc(u)) for u in value)
            out.append(".fi")


def synopsis(program, usage):
    rows = []
    for u in usage:
        if u.startswith(program + " ") or u == program:
            rest = u[len(program):].strip()
            rows.append("\\fB" + esc(program) + "\\fR " + esc(rest))
        else:
            rows.append(esc(u))
    return "\n.br\n".join(line_start(r) for r in rows)


def page(program, help_text, extra_text, version, date, commands=()):
    """The roff of one page. commands: (names, help text) of the subcommands (gantryctl)."""
    parts = parse(help_text)
    extra = parse(extra_text)
    summary = next((v for k, v in extra if k == "para" and v.startswith("summary:")), None)
    if summary is None:
        sys.exit(f"manpages: {program}.extra has no 'summary: ...' line")
    out = [
        f'.\\" {program}({1}): generated by scripts/manpages.py from `{program} --help` and',
        f'.\\" packaging/man/{program}.extra; edit those and run `scripts/manpages.py write`.',
        f'.TH {program.upper()} 1 "{date}" "gantryd {version}" "gantryd manual"',
        ".SH NAME",
        f"{esc(program)} \\- {esc(summary[len('summary:'):].strip())}",
        ".SH SYNOPSIS",
    ]
    usage = next((v for k, v in parts if k == "usage"), [program])
    out.append(synopsis(program, usage))
    body = [p for p in parts if p[0] != "usage"]
    # What comes before the first heading describes the program.
    first = next((i for i, p in enumerate(body) if p[0] == "heading"), len(body))
    if first:
        out.append(".SH DESCRIPTION")
    render_parts(body[:first], out, top=True)
    render_parts(body[first:], out, top=True)
    for names, text in commands:
        out.append(".SS " + esc(f"{program} " + ", ".join(names)))
        render_parts(parse(text), out, top=False)
    render_parts([p for p in extra if not (p[0] == "para" and p[1].startswith("summary:"))],
                 out, top=True)
    return "\n".join(out) + "\n"


def gantryctl_commands(binary, help_text):
    """Every command of gantryctl's "Commands:" list with its --help; commands whose help is the
    same but for the usage line are listed together, under each one's usage."""
    parts = parse(help_text)
    names = []
    for i, (kind, value) in enumerate(parts):
        if kind == "heading" and value.lower() == "commands" and i + 1 < len(parts):
            names = [term.split(" ")[0] for term, _ in parts[i + 1][1]]
    if not names:
        sys.exit("manpages: gantryctl --help lists no commands under 'Commands:'")
    groups = []  # [names, usage lines, rest of the help]
    for name in names:
        text = run_help(binary, name)
        b = blocks(text)
        usage = [re.sub(r"^usage:\s*", "", u.strip()) for u in b[0]]
        rest = "\n\n".join("\n".join(x) for x in b[1:])
        for g in groups:
            if g[2] == rest:
                g[0].append(name)
                g[1].extend(usage)
                break
        else:
            groups.append([[name], usage, rest])
    return [(g[0], "usage: " + "\n  ".join(g[1]) + "\n\n" + g[2]) for g in groups]


def generate(program, binary, version, date):
    help_text = run_help(binary)
    extra = (MAN_DIR / f"{program}.extra").read_text()
    commands = gantryctl_commands(binary, help_text) if program == "gantryctl" else ()
    return page(program, help_text, extra, version, date, commands)


def main():
    ap = argparse.ArgumentParser(description="Manual pages from --help (packaging/man).")
    ap.add_argument("mode", choices=["write", "check"])
    ap.add_argument("--build", default=str(ROOT / "build"), help="the build folder (default build/)")
    ap.add_argument("--bin", action="append", default=[], metavar="NAME=PATH",
                    help="a program's binary, instead of its place in the build folder")
    a = ap.parse_args()
    binaries = {n: Path(a.build) / p for n, p in BINARIES.items()}
    for spec in a.bin:
        name, _, path = spec.partition("=")
        if name not in BINARIES or not path:
            sys.exit(f"manpages: --bin {spec}: give NAME=PATH, NAME one of {', '.join(BINARIES)}")
        binaries[name] = Path(path)
    version, date = project_version(), changelog_date()
    differ = []
    for program, binary in binaries.items():
        if not binary.is_file():
            sys.exit(f"manpages: {binary} does not exist (build {program} first)")
        text = generate(program, str(binary), version, date)
        target = MAN_DIR / f"{program}.1"
        if a.mode == "write":
            target.write_text(text)
            print(f"manpages: wrote {target.relative_to(ROOT)}")
            continue
        have = target.read_text() if target.exists() else ""
        if have != text:
            differ.append(program)
            sys.stdout.writelines(difflib.unified_diff(
                have.splitlines(True), text.splitlines(True),
                f"packaging/man/{program}.1 (checked in)", f"from {binary} --help"))
    if differ:
        print(f"manpages: {', '.join(differ)}: the manual page differs from --help; run "
              "`python3 scripts/manpages.py write --build BUILD` and commit packaging/man/")
        return 1
    if a.mode == "check":
        print(f"manpages: {', '.join(binaries)}: the pages match --help (version {version}, {date})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
