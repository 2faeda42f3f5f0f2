"""A pymavlink autopilot for `sortie onboard`'s tests (tests/onboard.rs).

It speaks MAVLink 2 over UDP as an ArduCopter would: HEARTBEAT at 5 Hz and SYS_STATUS at
10 Hz with the 3D gyro present, enabled and healthy, until --fail-at seconds, when the
gyro's health bit clears. It answers COMMAND_LONG with COMMAND_ACK (ACCEPTED) unless
--no-ack, sends --value NAME=X as NAMED_VALUE_FLOAT at 10 Hz, and writes what it heard
from sortie as JSON: every COMMAND_LONG with its arrival time, the time the failing
SYS_STATUS first went out, sortie's STATUSTEXTs, NAMED_VALUE_INTs and HEARTBEATs.
"""

import argparse
import json
import os
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

GYRO = 1  # MAV_SYS_STATUS_SENSOR_3D_GYRO
ACCEL = 2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--fail-at", type=float, default=None)
    ap.add_argument("--no-ack", action="store_true")
    ap.add_argument("--value", action="append", default=[])
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{a.port}", source_system=1, source_component=1,
                                   dialect="ardupilotmega")
    heard = {"commands": [], "statustext": [], "named": {}, "heartbeats": 0, "fail_sent_at": None}
    values = [(n, float(x)) for n, x in (v.split("=") for v in a.value)]
    start = time.monotonic()
    next_hb = next_status = start
    while True:
        now = time.monotonic()
        t = now - start
        if t >= a.duration:
            break
        if now >= next_hb:
            m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                 0, 0, mavutil.mavlink.MAV_STATE_ACTIVE)
            next_hb += 0.2
        if now >= next_status:
            failed = a.fail_at is not None and t >= a.fail_at
            health = ACCEL if failed else GYRO | ACCEL
            if failed and heard["fail_sent_at"] is None:
                heard["fail_sent_at"] = t
            m.mav.sys_status_send(GYRO | ACCEL, GYRO | ACCEL, health, 100, 12000, -1, 80, 0, 0, 0, 0, 0, 0)
            for name, x in values:
                m.mav.named_value_float_send(int(t * 1000), name.encode(), x)
            next_status += 0.1
        msg = m.recv_match(blocking=True, timeout=0.005)
        while msg is not None:
            kind = msg.get_type()
            if kind == "COMMAND_LONG":
                heard["commands"].append({"t": time.monotonic() - start, "command": msg.command,
                                          "confirmation": msg.confirmation, "param1": msg.param1,
                                          "param2": msg.param2, "target": [msg.target_system, msg.target_component]})
                if not a.no_ack:
                    m.mav.command_ack_send(msg.command, mavutil.mavlink.MAV_RESULT_ACCEPTED)
            elif kind == "STATUSTEXT":
                heard["statustext"].append(msg.text)
            elif kind == "NAMED_VALUE_INT":
                heard["named"][msg.name] = heard["named"].get(msg.name, 0) + 1
            elif kind == "HEARTBEAT":
                if msg.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER and msg.get_srcComponent() == 191:
                    heard["heartbeats"] += 1
            msg = m.recv_match(blocking=False)
    with open(a.out, "w") as f:
        json.dump(heard, f)


if __name__ == "__main__":
    main()
