"""/diagnostics of the nodes: one diagnostic_msgs/DiagnosticArray with one status per publication."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from biped_ros.stamps import tick_to_stamp


def diagnostic_array(name: str, stamp_tick: int, level_ok: bool, message: str, values: dict,
                     hardware_id: str = "biped") -> DiagnosticArray:
    """A DiagnosticArray stamped at tick `stamp_tick` with one status `name`: level OK if `level_ok` else
    WARN, `message`, and `values` as key/value strings (str(v); booleans as "true"/"false")."""
    arr = DiagnosticArray()
    tick_to_stamp(stamp_tick, arr.header.stamp)
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = hardware_id
    st.level = DiagnosticStatus.OK if level_ok else DiagnosticStatus.WARN
    st.message = message
    st.values = [KeyValue(key=str(k), value=_value_text(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


def _value_text(v) -> str:
    return str(v).lower() if isinstance(v, bool) else str(v)
