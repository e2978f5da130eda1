"""The paper's headline run, timed and weighed: wall time and peak memory of the whole command.

    mdopt system=racecar optimizer=cma track=spielberg controller=pure_pursuit budget=9600 num_workers=24

with executor=local and executor=ray, each with tracking off and on (the default, MLflow in
``mlflow.db`` of the launch directory), as real ``mdopt`` subprocesses. Target: at most two
minutes each on a two-core machine.

    python benchmarks/bench_headline.py [--budget 9600] [--repeats 3] [--executors local ray] [--tracking none mlflow]

Wall time is the command's, from start to exit: imports, Ray's start and shutdown, MLflow,
the outputs and the plot included. The baseline, measured in the same invocation, is the
ideal two-core time of the loop: the serial executor's loop time over the whole budget
(``RunResult.loop_seconds``, in this process), halved. The serial run evaluates the very
candidates every executor's run does (the history is the same whatever the executor), so
this is their own time: a shorter calibration would not do, as the first generations'
candidates drive both laps and later ones often crash early (in a run on 2026-12-22, the first
tenth took 4.6 ms an evaluation, the rest 2.8). It is measured before the timed runs and after them,
and the mean of the two is the ideal, as the machine's speed drifts.

Memory: every process the command starts (the head, the pool's workers and
multiprocessing's resource tracker, or Ray's gcs_server, raylet, agents and actors)
inherits a marker environment variable, so a sampler thread finds the whole tree in
``/proc`` every 0.2 s, including processes Ray re-parents. For each process it keeps the
last ``VmHWM`` (the kernel's own high-water mark of its resident set, exact however short
the peak) read before it exited; their sum is the "sum of RSS peaks", an upper bound of
the tree's peak, since the processes' peaks need not coincide and pages shared between
them (libraries, Ray's object store) count once per process. The largest sum of ``Pss``
(``/proc/PID/smaps_rollup``: shared pages divided among their users) over the samples is
the "peak PSS", close to the memory the run really took, and a lower bound, being sampled.
Reading ``smaps_rollup`` costs the kernel about 20 ms each time for the headline's four
processes, a tenth of a core at this rate, which would slow the run it measures: so PSS is
read in one more run of each configuration, after the timed ones, which read only
``status`` and ``stat`` (under 2 ms a sample).
The head's own peak is given too, from ``wait4``'s ``ru_maxrss`` (exact). Runs share one
launch directory, so the timed runs find an existing MLflow store as repeated use does;
a short warm-up run (budget 240) per configuration is not counted. The last column, "others", is
the largest share of one CPU that processes outside the run took during a timed run: the
machine's busy time (/proc/stat) less the run's processes' (sampled from /proc/PID/stat)
and this script's. Near 0 %, the machine was quiet and the numbers are sound.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

MDOPT = str(Path(sys.executable).with_name("mdopt"))
HEADLINE = ["system=racecar", "optimizer=cma", "track=spielberg", "controller=pure_pursuit", "num_workers=24"]
MARK = "MDOPT_BENCH_MARK"
TICK = os.sysconf("SC_CLK_TCK")


def busy_seconds() -> float:
    """CPU time the whole machine has been busy since boot (/proc/stat), steal included."""
    user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, open("/proc/stat").readline().split()[1:9])
    return (user + nice + system + irq + softirq + steal) / TICK


def self_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


@dataclass(frozen=True)
class Measurement:
    seconds: float
    hwm_sum_mb: float  # sum over processes of VmHWM
    pss_peak_mb: float  # largest sampled sum of Pss
    head_mb: float  # the head's ru_maxrss
    processes: int
    others: float  # share of one CPU that processes outside the run took meanwhile


def _kib(text: str, field: str) -> int:
    for line in text.splitlines():
        if line.startswith(field):
            return int(line.split()[1])
    return 0


class Sampler(threading.Thread):
    """Reads VmHWM (and Pss, if ``pss``) of every process carrying ``MARK=mark`` every ``interval`` seconds."""

    def __init__(self, mark: str, pss: bool, interval: float = 0.2) -> None:
        super().__init__(daemon=True)
        self.needle = f"{MARK}={mark}".encode()
        self.pss = pss
        self.interval = interval
        self.hwm: dict[int, int] = {}  # pid -> KiB
        self.cpu: dict[int, float] = {}  # pid -> CPU seconds (user + system) at the last look
        self.pss_peak = 0
        self._stop_event = threading.Event()

    def run(self) -> None:
        while not self._stop_event.is_set():
            self.sample()
            self._stop_event.wait(self.interval)

    def sample(self) -> None:
        pss = 0
        for entry in os.scandir("/proc"):
            if not entry.name.isdigit():
                continue
            pid = int(entry.name)
            try:
                with open(f"/proc/{pid}/environ", "rb") as handle:
                    if self.needle not in handle.read().split(b"\0"):
                        continue
                with open(f"/proc/{pid}/status") as handle:
                    hwm = _kib(handle.read(), "VmHWM:")
                with open(f"/proc/{pid}/stat") as handle:
                    times = handle.read().rpartition(")")[2].split()[11:13]  # utime, stime
                self.cpu[pid] = (int(times[0]) + int(times[1])) / TICK
                if self.pss:
                    with open(f"/proc/{pid}/smaps_rollup") as handle:
                        pss += _kib(handle.read(), "Pss:")
            except OSError:  # gone meanwhile
                continue
            self.hwm[pid] = max(self.hwm.get(pid, 0), hwm)
        self.pss_peak = max(self.pss_peak, pss)

    def stop(self) -> None:
        self._stop_event.set()
        self.join()


def measure(workdir: Path, args: list[str], pss: bool = False) -> Measurement:
    mark = uuid.uuid4().hex
    env = {**os.environ, MARK: mark, "HYDRA_FULL_ERROR": "0"}
    sampler = Sampler(mark, pss)
    sampler.start()
    busy, mine, started = busy_seconds(), self_seconds(), time.perf_counter()
    with open(workdir / "stderr.txt", "w") as stderr:
        process = subprocess.Popen([MDOPT, *args], cwd=workdir, env=env, stdout=subprocess.DEVNULL, stderr=stderr)
        _, status, usage = os.wait4(process.pid, 0)
        process.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - started
    time.sleep(0.5)  # Ray's processes may outlive the driver by a moment
    sampler.stop()
    # The machine's busy time less the run's (sampled, so the last 0.2 s of a process can be
    # missed) and this process's: what everything else on the machine took.
    others = busy_seconds() - busy - sum(sampler.cpu.values()) - (self_seconds() - mine)
    if process.returncode != 0:
        raise SystemExit(f"mdopt {' '.join(args)} failed:\n{(workdir / 'stderr.txt').read_text()[-2000:]}")
    return Measurement(seconds, sum(sampler.hwm.values()) / 1024, sampler.pss_peak / 1024, usage.ru_maxrss / 1024,
                       len(sampler.hwm), max(0.0, others) / (time.perf_counter() - started))


def serial_loop_seconds(budget: int, workdir: Path) -> float:
    """The serial executor's loop time over ``budget`` evaluations, through the Python API (no start-up)."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    from mdopt.cli import CONFIG_MODULE, CONFIG_NAME, register_search_path
    from mdopt.run import run

    register_search_path()
    overrides = [*HEADLINE, f"budget={budget}", "executor=serial", "tracking=none", "progress=none"]
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        config = OmegaConf.to_container(compose(config_name=CONFIG_NAME, overrides=overrides), resolve=True)
    result = run(config, Path(tempfile.mkdtemp(dir=workdir)), launch_dir=workdir)  # type: ignore[arg-type]
    return result.loop_seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=9600)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--executors", nargs="+", default=["local", "ray"], choices=["local", "ray", "serial"])
    parser.add_argument("--tracking", nargs="+", default=["none", "mlflow"], choices=["none", "mlflow"])
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("mdopt " + " ".join([*HEADLINE, f"budget={args.budget}"]) + f"; medians of {args.repeats}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        before = serial_loop_seconds(args.budget, workdir)
        print(f"baseline: serial loop {before:.1f} s ({1e3 * before / args.budget:.2f} ms an evaluation)", flush=True)
        lines = []
        for executor in args.executors:
            for tracking in args.tracking:
                command = [*HEADLINE, f"budget={args.budget}", f"executor={executor}", f"tracking={tracking}",
                           "progress=none"]
                measure(workdir, [*command, "budget=240"])  # warm-up: caches, the MLflow store
                runs = [measure(workdir, command) for _ in range(args.repeats)]
                seconds = statistics.median(m.seconds for m in runs)
                spread = f"{min(m.seconds for m in runs):.1f}..{max(m.seconds for m in runs):.1f}"
                pss_peak = measure(workdir, command, pss=True).pss_peak_mb
                lines.append((executor, tracking, seconds, spread, runs, pss_peak))
                print(f"  {executor}, tracking {tracking}: {seconds:.1f} s", flush=True)
        after = serial_loop_seconds(args.budget, workdir)
        ideal = (before + after) / 4
        print(f"baseline again: serial loop {after:.1f} s; ideal two-core loop {ideal:.1f} s (the mean, halved)")
        print(f"{'executor':<9}{'tracking':<9}{'wall [s]':>9}{'/ ideal':>9}{'min..max [s]':>15}"
              f"{'sum RSS peaks':>15}{'peak PSS':>10}{'head':>8}{'procs':>7}{'others':>10}")
        for executor, tracking, seconds, spread, runs, pss_peak in lines:
            print(f"{executor:<9}{tracking:<9}{seconds:>9.1f}{seconds / ideal:>9.2f}{spread:>15}"
                  f"{statistics.median(m.hwm_sum_mb for m in runs):>12.0f} MB"
                  f"{pss_peak:>7.0f} MB"
                  f"{statistics.median(m.head_mb for m in runs):>5.0f} MB"
                  f"{statistics.median(m.processes for m in runs):>7.0f}"
                  f"{max(m.others for m in runs):>10.0%}", flush=True)
    print(f"load average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
