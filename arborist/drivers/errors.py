"""The drivers' errors: one hierarchy, so callers can stop the arm on any device fault.

`DeviceError` and its subclasses mean the device (or the link to it) failed or refused; they carry
the context a user needs to act (the device, the server, the reason). `JointLimitError` and
`FieldError` are bad input caught on the host before anything was sent.
"""

from __future__ import annotations

import math


class DeviceError(RuntimeError):
    """Any failure of the device or of the link to it."""


class DeviceNotFound(DeviceError):  # noqa: N818 (fixed names)
    """No device matches the requested VID/PID or path."""


class PermissionDenied(DeviceError):  # noqa: N818 (fixed names)
    """The device is present but this user may not open it (install the udev rule)."""


class DeviceDisconnected(DeviceError):  # noqa: N818 (fixed names)
    """The device went away mid-run (unplugged, reset, or the link was closed)."""


class DeviceTimeout(DeviceError):  # noqa: N818 (fixed names)
    """The device did not answer within the timeout."""


class MalformedReport(DeviceError):  # noqa: N818 (fixed names)
    """A report that is not a valid reply: wrong length, unknown server ID or a mismatched reply."""


class DeviceRejected(DeviceError):  # noqa: N818 (fixed names)
    """The device answered with an error report (ID 99): it rejected a request and changed nothing.

    Attributes: server (name of the rejected server, or its numeric ID as text), offending_id,
    reason (reason name from the spec, e.g. 'out_of_limits'), code, slot (payload slot or -1) and
    field (the request field in that slot, if known).
    """

    def __init__(
        self,
        server: str,
        offending_id: int,
        reason: str,
        code: int,
        slot: int,
        field: str | None,
        reason_doc: str = "",
    ):
        where = f"slot {slot}" + (f" ({field})" if field else "") if slot >= 0 else "no slot"
        detail = f": {reason_doc}" if reason_doc else ""
        super().__init__(
            f"device rejected '{server}' request (id {offending_id}): {reason} "
            f"(code {code}){detail}; {where}"
        )
        self.server = server
        self.offending_id = offending_id
        self.reason = reason
        self.code = code
        self.slot = slot
        self.field = field


class ProtocolSpecError(RuntimeError):
    """The protocol spec file is missing or malformed; the message names the file and the field."""


class FieldError(ValueError):
    """A request field is unknown, missing, not finite or outside the spec's min..max."""


class JointLimitError(ValueError):
    """A joint setpoint lies outside the robot description's limits (or is not finite).

    Attributes: joint (name), index, value_rad, lower_rad, upper_rad.
    """

    def __init__(
        self, joint: str, index: int, value_rad: float, lower_rad: float, upper_rad: float
    ):
        if math.isfinite(value_rad):
            problem = (
                f"{value_rad:.4f} rad ({math.degrees(value_rad):.1f} deg) is outside its limits "
                f"[{lower_rad:.4f}, {upper_rad:.4f}] rad "
                f"([{math.degrees(lower_rad):.1f}, {math.degrees(upper_rad):.1f}] deg)"
            )
        else:
            problem = f"setpoint {value_rad} is not a finite number"
        super().__init__(f"joint {index} '{joint}': {problem}; nothing was sent")
        self.joint = joint
        self.index = index
        self.value_rad = value_rad
        self.lower_rad = lower_rad
        self.upper_rad = upper_rad


class NotCalibrated(DeviceError):  # noqa: N818 (matches the protocol's reason not_calibrated)
    """The arm is not calibrated (no valid home offsets), so the board refuses to enable its drives;
    `arborist calibrate arm` or the mission node `calibrate` homes it."""


class FeedForwardError(ValueError):
    """A velocity feed-forward beyond the joint's bound (its max_velocity_rad_s, within the spec's).

    Attributes: joint (name), index, value_rad_s, limit_rad_s.
    """

    def __init__(self, joint: str, index: int, value_rad_s: float, limit_rad_s: float):
        super().__init__(
            f"joint {index} '{joint}': velocity feed-forward {value_rad_s:.4f} rad/s is beyond "
            f"its bound ±{limit_rad_s:.4f} rad/s; nothing was sent"
        )
        self.joint = joint
        self.index = index
        self.value_rad_s = value_rad_s
        self.limit_rad_s = limit_rad_s
