"""Boot the mps2-an386 firmware image in QEMU with its UART on a local TCP port.

    proc, url = boot_qemu(elf, flash=Path("flash.bin"), board="smadrive-9")
    port = serial.serial_for_url(url, baudrate=115200, timeout=0.02)

QEMU waits for the first client before it starts the guest (server=on,wait=on), so nothing the
firmware sends is lost. -icount makes guest time deterministic (edges exact in board ticks);
semihosting gives the firmware its command line (board=, flash=) and the host file that backs
its two table slots, so killing QEMU is a power cut.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

# One definition of the QEMU command line, the image path and the board names: the tools'.
from smadrive.boards import BOARD_BY_CHANNELS, MPS2_ELF, free_port, qemu_command


def boot_qemu(
    elf: Path = MPS2_ELF,
    flash: Path = Path("smadrive-mps2-flash.bin"),
    board: str = "smadrive-22",
    timeout: float = 10.0,
) -> tuple[subprocess.Popen, str]:
    """Start QEMU on a free port; returns the process and the pyserial URL of the board UART.

    Returns once QEMU listens (it prints "waiting for connection"); the guest starts when the
    caller opens the URL. QEMU's messages go to FLASH.qemu.log next to the flash file.
    """
    if shutil.which("qemu-system-arm") is None:
        raise FileNotFoundError(
            "qemu-system-arm not found (apt-get install qemu-system-arm)"
        )
    if not Path(elf).exists():
        raise FileNotFoundError(
            f"{elf} missing: cmake --preset arm && cmake --build --preset arm"
        )
    log_path = Path(flash).resolve().with_suffix(".qemu.log")
    for _attempt in range(5):
        port = free_port()
        # stderr to a file, not a pipe nobody reads: a full pipe would stall QEMU mid-test.
        with open(log_path, "w") as log:
            proc = subprocess.Popen(
                qemu_command(Path(elf), port, Path(flash).resolve(), board),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=log,
            )
        deadline = time.monotonic() + timeout
        seen = ""
        while time.monotonic() < deadline:
            seen = log_path.read_text(errors="replace")
            if "waiting for connection" in seen:
                return proc, f"socket://127.0.0.1:{port}"
            if proc.poll() is not None:
                break  # QEMU exited (e.g. the port was taken meanwhile)
            time.sleep(0.01)
        proc.kill()
        proc.wait()
        seen = log_path.read_text(errors="replace")
        if "Address already in use" not in seen:
            raise RuntimeError(f"QEMU did not start listening: {seen.strip()!r}")
    raise RuntimeError("QEMU: no free TCP port after 5 attempts")


def stop_qemu(proc: subprocess.Popen) -> None:
    """Kill QEMU at once: for the firmware this is a power cut."""
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=5)


def start_qemu(request, tmp_path: Path, channels: int, extra: list[str] = ()):
    """hil board factory (conftest BOARDS["qemu"]): the mps2-an386 image in QEMU."""
    import pytest

    sys.path.insert(0, str(Path(__file__).parent))
    from conftest import Board

    if channels not in BOARD_BY_CHANNELS:
        pytest.skip(f"qemu: no built-in board with {channels} channels")
    elf = Path(
        request.config.getoption("--qemu-elf", default=str(MPS2_ELF)) or MPS2_ELF
    )
    if shutil.which("qemu-system-arm") is None:
        pytest.skip("qemu-system-arm not installed")
    if not elf.exists():
        pytest.skip(f"mps2 image not built: {elf} missing (cmake --build --preset arm)")
    flash = tmp_path / "flash.bin"
    proc, url = boot_qemu(elf, flash, BOARD_BY_CHANNELS[channels])
    return Board("qemu", url, channels, True, proc, flash)


def register(boards: dict) -> None:
    """Add the qemu factory to a conftest BOARDS table (idempotent)."""
    boards.setdefault("qemu", start_qemu)


if __name__ == "__main__":
    # Manual use: boot the image and print the URL, until Ctrl-C.
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", type=Path, default=MPS2_ELF)
    ap.add_argument("--flash", type=Path, default=Path("smadrive-mps2-flash.bin"))
    ap.add_argument(
        "--board", default="smadrive-22", choices=sorted(BOARD_BY_CHANNELS.values())
    )
    args = ap.parse_args()
    qemu, serial_url = boot_qemu(args.elf, args.flash, args.board)
    print(serial_url, flush=True)
    try:
        qemu.wait()
    except KeyboardInterrupt:
        stop_qemu(qemu)
