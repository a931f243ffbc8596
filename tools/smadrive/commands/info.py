"""`smadrive info --port ADDRESS [--json]`: the board's identify reply and its state."""

from __future__ import annotations

import json

import click

from smadrive.commands.boardopts import handles_errors, port_option


@click.command("info")
@port_option
@click.option("--json", "as_json", is_flag=True, help="one JSON object")
@handles_errors
def command(port, as_json) -> None:
    """Print the board's identify reply (board, channels, versions, table CRC) and status."""
    from smadrive import api

    with api.connect(port) as board:
        info = board.info()
        st = board.status()
    if as_json:
        d = info.to_dict()
        d["status"] = {k: v for k, v in st.items() if k not in ("heat_mk", "hold_code")}
        d["status"]["heat_mk"] = st["heat_mk"]
        click.echo(json.dumps(d))
        return
    click.echo(f"address    {port}")
    click.echo(f"board      {info.board}, {info.channels} channels, tick {info.tick_us} us")
    click.echo(f"firmware   {info.firmware}, protocol {info.protocol}, window {info.window}")
    click.echo(f"reset      {info.reset_reason}")
    if info.crc is None:
        click.echo("table      none (flash one: smadrive flash FILE --port ADDRESS)")
    else:
        click.echo(
            f"table      crc {info.crc_text} in slot {info.active_slot}: {info.patterns} "
            f"patterns, PWM period {info.pwm_period} ticks, at most {info.max_channels_on} on"
        )
    for i, s in enumerate(info.slots):
        state = "valid" if s["valid"] else "empty/invalid"
        click.echo(
            f"slot {i}     {state}, sequence {s['sequence']}, {s['length']} bytes, "
            f"crc 0x{s['crc']:08X}"
        )
    fault = f", fault {st['fault']}" if st["state"] == "fault" else ""
    click.echo(f"state      {st['state']}{fault}, tick {st['tick']}")
