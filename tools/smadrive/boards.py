"""Board addresses: pyserial URLs, and posix://, qemu://, twin:// that start an emulated board.

    with open_board("qemu://?channels=9") as b:     # boots the M4 image in QEMU
        link = Link(b.port)

| address | what is opened |
|---|---|
| `/dev/ttyACM0`, `COM3`, `socket://host:port`, `rfc2217://...` | that port (pyserial URL) |
| `posix://?channels=9&virtual_time=1` | build/host/.../sma_posix on a pty, temporary flash |
| `qemu://?channels=9` | build/arm/.../smadrive-mps2-an386.elf in QEMU on a free TCP port |
| `twin://?channels=9` | the twin's virtual board, `build/host/sim/smatwin serve --tcp PORT` |

Query options (all optional): `channels` (9 or 22), `flash=PATH` (keep the board's flash in
this file across runs; default a temporary file, a fresh board), `exe=PATH` / `elf=PATH`
(another binary), posix `virtual_time=1` (board time advances only while there is work,
deterministic edges) and `trace=PATH` (PWM edge trace), qemu `icount=N` (guest time shift,
default 4), twin `pty=1` (serve on a pty instead of TCP), `scene=PATH` and `speed=X` (board
time paced at X times the wall clock).

Every spawned process is stopped when the board is closed (also at interpreter exit): SIGTERM,
then SIGKILL after 3 s; for QEMU an immediate kill, which the firmware sees as a power cut.
"""

from __future__ import annotations

import atexit
import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from smadrive.errors import NoBoardError, TargetMissingError

ROOT = Path(os.environ.get("SMADRIVE_ROOT", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("SMADRIVE_BUILD", ROOT / "build"))
POSIX_EXE = BUILD / "host" / "firmware" / "ports" / "posix" / "sma_posix"
MPS2_DIR = BUILD / "arm" / "firmware" / "ports" / "mps2-an386"
MPS2_ELF = MPS2_DIR / "smadrive-mps2-an386.elf"
TWIN_EXE = BUILD / "host" / "sim" / "smatwin"
BOARD_BY_CHANNELS = {9: "smadrive-9", 22: "smadrive-22"}
BAUDRATE = 115200
EMULATED = ("posix", "qemu", "twin")

_open_boards: list[OpenBoard] = []


@dataclass
class OpenBoard:
    """An opened board address: the pyserial `port`, and what was spawned to provide it."""

    address: str
    kind: str  # "serial", "posix", "qemu" or "twin"
    serial_url: str
    port: object = None
    channels: int | None = None
    virtual_time: bool = False
    proc: subprocess.Popen | None = None
    flash: Path | None = None
    tmpdir: tempfile.TemporaryDirectory | None = None
    log: list[str] = field(default_factory=list)
    closed: bool = False

    def __enter__(self) -> OpenBoard:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def alive(self) -> bool:
        return self.proc is None or self.proc.poll() is None

    def kill(self) -> None:
        """Cut the power of an emulated board at once (tests: a power cut mid-operation)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self.port is not None:
            try:
                self.port.close()
            except OSError:
                pass
        if self.proc is not None and self.proc.poll() is None:
            if self.kind == "qemu":
                self.proc.kill()
            else:
                self.proc.terminate()
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        for stream in (self.proc.stdout, self.proc.stderr) if self.proc else ():
            if stream is not None:
                stream.close()
        if self.tmpdir is not None:
            self.tmpdir.cleanup()
        if self in _open_boards:
            _open_boards.remove(self)


@atexit.register
def _close_all() -> None:
    for b in list(_open_boards):
        b.close()


def _options(query: str) -> dict[str, str]:
    return {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}


def _flag(opts: dict[str, str], key: str, default: bool = False) -> bool:
    v = opts.get(key)
    if v is None:
        return default
    return v.lower() in ("1", "true", "yes", "on", "")


def _channels(opts: dict[str, str], address: str) -> int:
    try:
        n = int(opts.get("channels", "9"))
    except ValueError:
        raise NoBoardError(
            f"{address}: channels={opts['channels']!r} is not a number", "use channels=9 or 22"
        ) from None
    if n not in BOARD_BY_CHANNELS:
        raise NoBoardError(f"{address}: no emulated board with {n} channels", "use 9 or 22")
    return n


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serial(url: str, address: str, timeout: float):
    import serial  # pyserial

    try:
        return serial.serial_for_url(url, baudrate=BAUDRATE, timeout=timeout, write_timeout=5)
    except (serial.SerialException, OSError, ValueError) as e:
        raise NoBoardError(
            f"{address}: cannot open the port: {e}",
            "check the address (e.g. /dev/ttyACM0, socket://host:port, posix://, qemu://)",
        ) from None


def open_board(address: str, timeout: float = 0.02) -> OpenBoard:
    """Open a board address (see the module docstring); close() it, or use it with `with`."""
    parts = urlsplit(address)
    scheme = parts.scheme if "://" in address else ""
    opts = _options(parts.query)
    if scheme == "posix":
        b = _start_posix(address, opts)
    elif scheme == "qemu":
        b = _start_qemu(address, opts)
    elif scheme == "twin":
        b = _start_twin(address, opts)
    else:
        b = OpenBoard(address, "serial", address)
    _open_boards.append(b)
    try:
        if b.port is None:
            b.port = _serial(b.serial_url, address, timeout)
        else:
            b.port.timeout = timeout
    except BaseException:
        b.close()
        raise
    return b


def _exe(opts: dict[str, str], key: str, default: Path, what: str, build_hint: str) -> Path:
    exe = Path(opts.get(key) or default)
    if not exe.exists():
        raise TargetMissingError(f"{what} not built: {exe} missing", build_hint)
    return exe


def _tmp_flash(b: OpenBoard, opts: dict[str, str]) -> Path:
    if opts.get("flash"):
        return Path(opts["flash"]).resolve()
    b.tmpdir = tempfile.TemporaryDirectory(prefix="smadrive-board-")
    return Path(b.tmpdir.name) / "flash.bin"


def _start_posix(address: str, opts: dict[str, str]) -> OpenBoard:
    exe = _exe(
        opts,
        "exe",
        POSIX_EXE,
        "posix port",
        "cmake --preset host && cmake --build --preset host -j2",
    )
    channels = _channels(opts, address)
    virtual = _flag(opts, "virtual_time")
    b = OpenBoard(address, "posix", "", channels=channels, virtual_time=virtual)
    b.flash = _tmp_flash(b, opts)
    if b.tmpdir is None:
        b.tmpdir = tempfile.TemporaryDirectory(prefix="smadrive-board-")
    pty = Path(b.tmpdir.name) / "sma.pty"
    cmd = [str(exe), "--pty", str(pty), "--flash", str(b.flash), "--channels", str(channels)]
    if virtual:
        cmd.append("--virtual-time")
    if opts.get("trace"):
        cmd += ["--trace", str(Path(opts["trace"]).resolve())]
    b.proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    line = b.proc.stdout.readline()
    if line.strip() != "READY":
        b.close()
        raise NoBoardError(
            f"{address}: sma_posix did not start (printed {line.strip()!r})",
            f"run {exe} --help to see why",
        )
    for _ in range(200):
        if pty.exists():
            break
        time.sleep(0.01)
    b.serial_url = str(pty)
    return b


def qemu_command(elf: Path, port: int, flash: Path, board: str, shift: int = 4) -> list[str]:
    return [
        "qemu-system-arm",
        "-M", "mps2-an386",
        "-nographic",
        "-monitor", "none",
        "-serial", f"tcp:127.0.0.1:{port},server=on,wait=on,nodelay=on",
        "-semihosting-config",
        f"enable=on,target=native,arg=smadrive,arg=board={board},arg=flash={flash}",
        "-icount", f"shift={shift},sleep=off",
        "-kernel", str(elf),
    ]  # fmt: skip


def find_mps2_elf() -> Path:
    if MPS2_ELF.exists():
        return MPS2_ELF
    found = sorted(glob.glob(str(MPS2_DIR / "*.elf")))
    return Path(found[0]) if found else MPS2_ELF


def _start_qemu(address: str, opts: dict[str, str]) -> OpenBoard:
    if shutil.which("qemu-system-arm") is None:
        raise TargetMissingError(
            f"{address}: qemu-system-arm not found", "apt-get install qemu-system-arm"
        )
    elf = _exe(
        opts,
        "elf",
        find_mps2_elf(),
        "mps2-an386 firmware image",
        "cmake --preset arm && cmake --build --preset arm -j2",
    )
    channels = _channels(opts, address)
    try:
        shift = int(opts.get("icount", "4"))
    except ValueError:
        raise NoBoardError(f"{address}: icount must be a number", "e.g. icount=4") from None
    b = OpenBoard(address, "qemu", "", channels=channels, virtual_time=True)
    b.flash = _tmp_flash(b, opts)
    for _attempt in range(5):
        port = free_port()
        b.proc = subprocess.Popen(
            qemu_command(elf, port, b.flash, BOARD_BY_CHANNELS[channels], shift),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        seen = ""
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            line = b.proc.stderr.readline()
            if not line:
                break  # QEMU exited (e.g. the port was taken meanwhile)
            seen += line
            if "waiting for connection" in line:
                # QEMU starts the guest when the first client connects (wait=on): nothing the
                # firmware sends is lost. Its stderr is not read again; stop it filling up.
                b.proc.stderr.close()
                b.proc.stderr = None
                b.serial_url = f"socket://127.0.0.1:{port}"
                return b
        b.proc.kill()
        b.proc.wait()
        b.proc.stderr.close()
        b.proc = None
        if "Address already in use" not in seen:
            b.close()
            raise NoBoardError(f"{address}: QEMU did not start: {seen.strip()!r}")
    b.close()
    raise NoBoardError(f"{address}: QEMU found no free TCP port after 5 attempts", "retry")


def twin_serves(exe: Path) -> bool:
    """Whether this smatwin build has the `serve` command (the twin as a virtual board)."""
    try:
        r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "serve" in (r.stdout + r.stderr)


def _start_twin(address: str, opts: dict[str, str]) -> OpenBoard:
    exe = _exe(
        opts,
        "exe",
        TWIN_EXE,
        "twin virtual board",
        "cmake --preset host && cmake --build --preset host -j2",
    )
    if not twin_serves(exe):
        raise TargetMissingError(
            f"twin virtual board not built: {exe} has no `serve` command",
            "the twin's `smatwin serve` (issue 5 item 1) is not in this build yet; "
            "use posix:// or qemu:// meanwhile",
        )
    channels = _channels(opts, address)
    b = OpenBoard(address, "twin", "", channels=channels, virtual_time=True)
    b.tmpdir = tempfile.TemporaryDirectory(prefix="smadrive-twin-")
    # Only what the address asks for: `smatwin serve --pty PATH | --tcp PORT`.
    extra = ["--channels", str(channels)] if "channels" in opts else []
    if opts.get("scene"):
        extra += ["--scene", str(Path(opts["scene"]).resolve())]
    if opts.get("speed"):  # board time at most `speed` x the wall clock (1: like a board)
        extra += ["--speed", opts["speed"]]
    if opts.get("flash"):  # `smatwin serve --flash FILE`: the table survives the twin
        b.flash = Path(opts["flash"]).resolve()
        extra += ["--flash", str(b.flash)]
    # A pty by default: its small kernel buffer keeps the unpaced twin's telemetry from running
    # seconds ahead of a reply, as it does with sma_posix; a loopback socket buffers megabytes,
    # so `tcp=1` (remote use) wants `speed=1` too when the host reads telemetry.
    use_tcp = _flag(opts, "tcp") or not _flag(opts, "pty", default=True)
    if not use_tcp:
        pty = Path(b.tmpdir.name) / "twin.pty"
        b.proc = subprocess.Popen(
            [str(exe), "serve", "--pty", str(pty), *extra],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for _ in range(500):
            if pty.exists() or b.proc.poll() is not None:
                break
            time.sleep(0.01)
        if not pty.exists():
            b.close()
            raise NoBoardError(f"{address}: smatwin serve did not create {pty}")
        b.serial_url = str(pty)
        return b
    port = free_port()
    b.proc = subprocess.Popen(
        [str(exe), "serve", "--tcp", str(port), *extra],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    b.serial_url = f"socket://127.0.0.1:{port}"
    # The connection itself is the readiness probe: a separate probe could take the twin's one
    # client slot.
    import serial

    deadline = time.monotonic() + 10
    while True:
        if b.proc.poll() is not None:
            b.close()
            raise NoBoardError(f"{address}: smatwin serve exited with status {b.proc.returncode}")
        try:
            b.port = serial.serial_for_url(b.serial_url, baudrate=BAUDRATE, timeout=0.02)
            return b
        except (serial.SerialException, OSError):
            if time.monotonic() > deadline:
                b.close()
                raise NoBoardError(f"{address}: smatwin serve never listened on {port}") from None
            time.sleep(0.05)


def describe(address: str) -> str:
    """A short human name of an address for messages."""
    scheme = address.split("://", 1)[0] if "://" in address else ""
    if scheme in EMULATED:
        return f"{scheme} board ({address})"
    return address
