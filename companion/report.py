"""Flight report: ``companion report LOG_DIR [--out DIR]`` turns one flight's logs into PNG plots.

Reads the flight folder the daemon writes (``flight.tlog``, ``events.jsonl``, ``summary.json``,
``plan-outbound.json``, ``plan-return.json``), converts MAVLink LOCAL_NED to the room frame with the
flight's :class:`mission.frames.FrameAlignment` (``summary.json`` ``frame``), and writes:

- ``path_3d.png``      planned vs flown path in 3D with the obstacles (as the seed's Figs. 9-11)
- ``path_top.png``     the same seen from above (Fig. 12)
- ``velocity.png``     speed and velocity components over time (Fig. 13)
- ``attitude.png``     roll, pitch and heading over time
- ``tracking_error.png`` distance from the flown position to the setpoint in force at the same time
- ``battery.png``      battery voltage and remaining charge
- ``sensing.png``      (sensing on: ``sensing.csv`` in the folder) distance to the nearest person and to the
  nearest unmapped return over time

and prints the summary table. Parsing (:func:`load_flight`) and arithmetic (:func:`tracking_error`) are
apart from drawing; only :func:`main` prints.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from companion import report_plots
from companion.flight_analysis import event_times, flight_tracking_error, path_length_m, tracking_error
from companion.flight_record import (
    FlightRecord,
    ReportError,
    Series,
    alignment_from_summary,
    is_offboard,
    load_flight,
    read_tlog,
)
from companion.summary_table import print_summary, summary_rows

PLOTS = ("path_3d.png", "path_top.png", "velocity.png", "attitude.png", "tracking_error.png", "battery.png")
SENSING_PLOT = "sensing.png"  # in addition to PLOTS when the flight had sensing on

__all__ = ["PLOTS", "FlightRecord", "ReportError", "Series", "alignment_from_summary", "event_times",
           "flight_tracking_error", "is_offboard", "load_flight", "main", "path_length_m", "read_tlog",
           "summary_rows", "tracking_error"]


def main(argv: list[str] | None = None) -> int:
    """``companion report LOG_DIR [--out DIR]``: exit 0 with the plots written, 2 for a bad LOG_DIR."""
    parser = argparse.ArgumentParser(prog="companion report",
                                     description="Plots and a summary table from one flight's logs.")
    parser.add_argument("log_dir", metavar="LOG_DIR", help="a flight folder (logs/<date>-<map>-<place>)")
    parser.add_argument("--out", default=None, help="where the PNG files go (default: LOG_DIR/plots)")
    parser.add_argument("--map", default=None, help="room map, if summary.json does not name a readable one")
    args = parser.parse_args(argv)
    try:
        record = load_flight(args.log_dir)
        room_map = report_plots.room_map_for(record, args.map)
        out = Path(args.out) if args.out else Path(args.log_dir) / "plots"
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ReportError(f"{out}: cannot create: {exc.strerror or exc}") from None
        written = report_plots.write_all(record, room_map, out)
    except ReportError as exc:
        print(f"companion report: {exc}", file=sys.stderr)
        return 2

    console = print_summary(summary_rows(record), f"flight {record.log_dir.name}", record.warnings)
    console.print(f"plots ({len(written)}) in [bold]{out}[/]: " + ", ".join(p.name for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
