"""MAVLink link to a vehicle (pymavlink); filled by the MAVLink issue."""
