"""Runs a command (or a Python script, in this interpreter) and adds the
peak RSS of its largest process to the JSON result line it prints.

    python peer_rss.py script.py ARGS...    (runs the script in this interpreter)
    python peer_rss.py -- COMMAND ARGS...   (runs a command)
"""

import json
import os
import resource
import subprocess
import sys


def main():
    args = sys.argv[1:]
    cmd = args[1:] if args[0] == "--" else [sys.executable, *args]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-4000:])
        sys.exit(proc.returncode)
    # ru_maxrss of the children: the largest resident set any of them reached (KiB).
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    for line in proc.stdout.splitlines()[::-1]:
        s = line.strip()
        if s.startswith("RESULT "):
            s = s[len("RESULT "):]
        if s.startswith("{"):
            r = json.loads(s)
            r["peak_rss_bytes"] = rss
            print("RESULT " + json.dumps(r))
            return
    sys.stderr.write("no result line in:\n" + proc.stdout[-4000:])
    sys.exit(1)


if __name__ == "__main__":
    main()
