"""What the benchmark scripts share: one command timed as the README's figures are."""
import os
import subprocess
import sys
import time


def timed(cmd):
    """Runs `cmd` (output discarded); its wall seconds, CPU seconds (user + system, from wait4)
    and peak RSS in MB. Exits with the command's stderr if it fails."""
    t = time.perf_counter()
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    elapsed = time.perf_counter() - t
    err = proc.stderr.read().decode()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{err}")
    return elapsed, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0
