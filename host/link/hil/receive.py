"""The receiving side of a HIL run: every frame the device sends, decoded
with the DBC and counted -- the cumulative acknowledgements (FW_ACK), the
turntable commands (TT_COMMAND, into the run's CommandSchedule), the
firmware's status (FW_STATUS, FW_STATUS2) -- and foreign, unknown or
malformed frames counted and ignored.

Acknowledgements are cumulative and may come in any company and order; a
TT_COMMAND may be overtaken by a later FW_ACK (a reordering transport):
FW_ACK.commands counts the commands issued up to its sample, so the
commands are known complete through the highest ack whose count matches
(commands_known_ack)."""

from __future__ import annotations

import can

from ...sim.turntable import Command
from .. import dbc
from .frames import ID
from .schedule import CommandSchedule

# FW_ACK.commands counts modulo its width in the DBC (16 bits)
COMMAND_COUNT_MODULO = 2 ** dbc.database().get_message_by_name("FW_ACK").get_signal_by_name("commands").length


class DeviceReports:
    """What the device has said so far."""

    def __init__(self, schedule: CommandSchedule):
        self.schedule = schedule
        self.codec = dbc.codec()
        self.counts = {"frames_received": 0, "acks": 0, "duplicate_acks": 0, "out_of_order_acks": 0,
                       "tt_commands": 0, "unknown_frames": 0, "malformed_frames": 0, "status_frames": 0}
        self.fw_status: dict = {}
        self.fw_status2: dict = {}
        self.faults_seen = 0
        self.last_ack = 0
        self.last_ack_commands = 0  # FW_ACK.commands of the highest ack
        self.commands_known_ack = 0  # the highest ack whose TT_COMMANDs are all in
        self.step_commands = 0  # TT_COMMANDs received that were issued at steps (not the start-up one)
        self.end_sent = False  # the host has sent RUN_END
        self.status_after_end = False  # a FW_STATUS2 came after it

    def on_frame(self, msg: can.Message) -> None:
        counts = self.counts
        counts["frames_received"] += 1
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            counts["unknown_frames"] += 1  # foreign traffic on the bus: counted, ignored
            return
        try:
            values = self.codec.unpack_raw(msg.arbitration_id, msg.data)
        except dbc.UnknownFrame:
            counts["unknown_frames"] += 1
            return
        except dbc.MalformedFrame:
            counts["malformed_frames"] += 1
            return
        fid = msg.arbitration_id
        if fid == ID["FW_ACK"]:
            self._on_ack(*values)
        elif fid == ID["TT_COMMAND"]:
            seq, mode, rate, angle = values
            if (seq == 0 and self.schedule.has_initial_command) or seq in self.schedule.issued:
                return  # the start-up command repeats until the first sample; a duplicate
            counts["tt_commands"] += 1
            self.step_commands += seq > 0  # what FW_ACK.commands counts
            self.schedule.add(seq, Command(int(mode), float(rate), float(angle)))
            self._commands_check()
        elif fid in (ID["FW_STATUS"], ID["FW_STATUS2"]):
            counts["status_frames"] += 1
            (self.fw_status if fid == ID["FW_STATUS"] else self.fw_status2).update(self.codec.decode(fid, msg.data))
            self.status_after_end = self.status_after_end or (self.end_sent and fid == ID["FW_STATUS2"])
        # IMU_SAMPLE, TT_ENCODER, HOST_CONTROL: our own frames (a bus that echoes, a bridge that loops them back)

    def _on_ack(self, seq: int, _health: int, faults: int, commands: int) -> None:
        self.faults_seen |= faults
        self.counts["acks"] += 1
        if seq == self.last_ack and seq != 0:
            self.counts["duplicate_acks"] += 1
        elif seq < self.last_ack:
            self.counts["out_of_order_acks"] += 1
        if seq >= self.last_ack:
            self.last_ack = seq
            self.last_ack_commands = commands
            self._commands_check()

    def _commands_check(self) -> None:
        """The highest ack's commands all in (counted apart from the start-up one)?"""
        if self.step_commands % COMMAND_COUNT_MODULO == self.last_ack_commands:
            self.commands_known_ack = max(self.commands_known_ack, self.last_ack)
