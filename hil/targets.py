"""The board under test, whatever it is: start, connect, power-cut and reboot it, from data.

`--board posix|qemu|twin` starts an emulated board (its data in hil/boards/NAME.toml); any
other value is a pyserial URL of a real board (/dev/ttyACM0, socket://host:port), described
by hil/boards/bench.toml or --board-data FILE. Tests see one `Target`:

    target.link()           a connected smadrive.protocol.Link (a new session)
    target.kill()           power cut (emulated boards with can_kill)
    target.boot()           power on again with the same flash
    target.events           telemetry collected by the current link
"""

from __future__ import annotations

import subprocess
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from smadrive import boards as sb
from smadrive import protocol as pr

HERE = Path(__file__).resolve().parent
BOARDS_DIR = HERE / "boards"
EMULATED = ("posix", "qemu", "twin")
# The sphere's scene for a 22-channel twin (hil --twin-scene auto).
SPHERE_SCENE = HERE.parent / "sim" / "scenes" / "sphere-crawl.toml"


def twin_serves_scene(scene: Path, exe: Path = sb.TWIN_EXE) -> bool:
    """Whether this twin build serves `scene` as a 22-channel board: `smatwin serve` started
    on it must print READY (a build without sphere serving refuses the scene at start)."""
    import tempfile

    if not scene.exists() or not exe.exists():
        return False
    with tempfile.TemporaryDirectory(prefix="smadrive-hil-probe-") as tmp:
        cmd = [str(exe), "serve", "--pty", f"{tmp}/p"]
        cmd += ["--channels", "22", "--scene", str(scene)]
        try:
            p = subprocess.Popen(
                cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL, text=True,
            )  # fmt: skip
        except OSError:
            return False
        try:
            ok = p.stdout.readline().strip() == "READY"
        finally:
            p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            p.stdout.close()
        return ok


@dataclass
class BoardData:
    """Wiring and tolerances of one board (hil/boards/*.toml); see docs/hil.md."""

    name: str
    kind: str
    channels: int
    tick_us: int
    board_name: str
    window: int
    virtual_time: bool
    timing_tolerance_ticks: int
    estop_latency_ticks: int
    heartbeat_slack_ticks: int
    can_kill: bool
    flash_cut: bool
    cut_points: int
    property_examples: int
    realtime: bool
    max_table: int
    path: Path | None = None

    @classmethod
    def load(cls, path: Path) -> BoardData:
        with open(path, "rb") as f:
            d = tomllib.load(f)
        fields = set(cls.__dataclass_fields__) - {"path"}
        missing = fields - set(d)
        unknown = set(d) - fields
        if missing or unknown:
            raise ValueError(
                f"{path}: missing keys {sorted(missing)}, unknown keys {sorted(unknown)}"
            )
        return cls(**d, path=path)


def board_data(board: str, data_file: str | None) -> BoardData:
    if data_file:
        return BoardData.load(Path(data_file))
    if board in EMULATED:
        return BoardData.load(BOARDS_DIR / f"{board}.toml")
    return BoardData.load(BOARDS_DIR / "bench.toml")


@dataclass
class Target:
    """One board under test. Emulated boards get a fresh flash file per Target."""

    data: BoardData
    address: str  # posix | qemu | twin | a pyserial URL
    workdir: Path
    channels: int
    posix_exe: Path = sb.POSIX_EXE
    proc: subprocess.Popen | None = None
    opened: sb.OpenBoard | None = None
    port: object = None
    link_: pr.Link | None = None
    boots: int = 0
    traces: list[Path] = field(default_factory=list)
    scene: str | None = None  # twin: the scene it serves (None: the twin's default)

    @property
    def flash(self) -> Path:
        return self.workdir / "flash.bin"

    @property
    def kind(self) -> str:
        return self.data.kind

    @property
    def virtual_time(self) -> bool:
        return self.data.virtual_time

    # ---- power ----
    def boot(self, extra: list[str] = (), realtime: bool = False) -> None:
        """Power the board on (emulated: start it on the flash file of this Target).

        posix only: `extra` arguments for sma_posix (--power-cut-after-bytes N, ...), and
        `realtime` to run without --virtual-time."""
        self.close_port()
        self._release_opened()
        self.boots += 1
        if self.kind == "posix":
            self._boot_posix(list(extra), realtime)
        elif self.kind == "qemu":
            self.opened = sb.open_board(
                f"qemu://?channels={self.channels}&flash={self.flash}"
            )
            self.port = self.opened.port
            self.proc = self.opened.proc
        elif self.kind == "twin":
            # its flash in a file mapped shared: a killed twin keeps what it wrote
            scene = f"&scene={self.scene}" if self.scene else ""
            self.opened = sb.open_board(
                f"twin://?channels={self.channels}&flash={self.flash}{scene}"
            )
            self.port = self.opened.port
            self.proc = self.opened.proc
        else:
            self.opened = sb.open_board(self.address)
            self.port = self.opened.port

    def fresh(self) -> None:
        """Emulated boards: a new board (erased flash, coils at rest), booted."""
        if self.kind == "serial":
            raise RuntimeError("a real board cannot be made fresh")
        self.close()
        self.flash.unlink(missing_ok=True)
        self.boot()

    def _boot_posix(self, extra: list[str], realtime: bool) -> None:
        self.stop_process()
        pty = self.workdir / "sma.pty"
        pty.unlink(missing_ok=True)
        trace = self.workdir / f"trace-{self.boots}.txt"
        self.traces.append(trace)
        cmd = [str(self.posix_exe), "--pty", str(pty), "--flash", str(self.flash)]
        cmd += ["--channels", str(self.channels), "--trace", str(trace)]
        if not realtime:
            cmd.append("--virtual-time")
        self.stderr_path = self.workdir / f"stderr-{self.boots}.txt"
        with open(self.stderr_path, "w") as err:
            self.proc = subprocess.Popen(
                cmd + extra, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=err,
                text=True,
            )  # fmt: skip
        line = self.proc.stdout.readline()
        if line.strip() != "READY":
            self.proc.kill()
            raise RuntimeError(
                f"sma_posix did not start: {line!r} {self.stderr_text()}"
            )
        for _ in range(200):
            if pty.exists():
                break
            time.sleep(0.005)
        import serial

        self.port = serial.serial_for_url(str(pty), baudrate=115200, timeout=0.02)

    def stderr_text(self) -> str:
        p = getattr(self, "stderr_path", None)
        return p.read_text(errors="replace") if p and p.exists() else ""

    def kill(self) -> None:
        """Cut the power at once (SIGKILL of the posix process or of QEMU)."""
        if not self.data.can_kill:
            raise RuntimeError(f"{self.data.name}: the board cannot be power-cut")
        self.close_port()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
        if self.proc is not None:
            self.proc.wait(timeout=5)

    def alive(self) -> bool:
        return self.proc is None or self.proc.poll() is None

    def wait_exit(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    # ---- sessions ----
    def link(self, timeout: float = 0.5, retries: int = 8) -> pr.Link:
        """A new session: CONNECT on the current port (the board keeps its state)."""
        if self.port is None:
            self.boot()
        self.port.reset_input_buffer()
        self.link_ = pr.Link(self.port, timeout=timeout, retries=retries)
        self.link_.connect()
        return self.link_

    def pin_trace(self) -> list[tuple[int, int, int]]:
        """posix: the edges the port's PWM emulation drove since the last boot."""
        from check_trace import read_pin_trace

        return read_pin_trace(str(self.traces[-1]))

    def close_port(self) -> None:
        if self.port is not None:
            try:
                self.port.close()
            except OSError:
                pass
        self.port = None
        self.link_ = None

    def stop_process(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        if self.proc is not None and self.proc.stdout is not None:
            self.proc.stdout.close()
        self.proc = None

    def _release_opened(self) -> None:
        if self.opened is not None:
            self.opened.port = None  # closed by close_port already
            self.opened.close()  # QEMU: killed (a power cut), its flash file kept
            self.opened = None
            self.proc = None

    def close(self) -> None:
        self.close_port()
        self._release_opened()
        self.stop_process()
