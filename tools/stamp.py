"""The one stamp a measured page carries: the commit measured, the date and
the CPU (the device is the caller's: it knows which one it ran on). Shared
by tools/performance.py and tools/accuracy.py. Standard library only."""

import datetime
import os
import re
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def git(*args):
    return subprocess.run(["git"] + list(args), cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()


def stamp(allow_dirty=False, hint="commit them first"):
    """{commit, date, cpu}; exits on a dirty tree unless `allow_dirty` (then
    the commit reads `+changes`)."""
    dirty = git("status", "--porcelain")
    if dirty and not allow_dirty:
        sys.exit("the tree has changes the stamp's commit would not name; %s:\n%s" % (hint, dirty))
    cpu = "unknown CPU"
    with open("/proc/cpuinfo", encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {"commit": git("rev-parse", "--short", "HEAD") + ("+changes" if dirty else ""),
            "date": datetime.date.today().isoformat(),
            "cpu": "%d cores, %s" % (os.cpu_count(), re.sub(r"\s+", " ", cpu))}


def replace_blocks(path, blocks):
    """Replaces the body of each `<!-- measured:NAME -->` … `<!-- /measured:NAME -->`
    block of `path` with `blocks[NAME]`."""
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    for name, body in blocks.items():
        pattern = re.compile(r"(<!-- measured:%s -->\n)(?:.*?\n)?(<!-- /measured:%s -->)" % (name, name), re.S)
        if not pattern.search(text):
            sys.exit("%s: no <!-- measured:%s --> … <!-- /measured:%s --> block" % (path, name, name))
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
