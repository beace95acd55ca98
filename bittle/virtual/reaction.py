"""What the virtual board does with a command it has read: the firmware's ``reaction()`` (src/reaction.h).

:class:`Reactions` is the command half of :class:`bittle.virtual.board.Board`: each token's handler, the gyro
commands by firmware version, and the blocking eased moves they start. Numbers and formats come from :mod:`opencat`.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from opencat.boards import N_JOINTS, NYBOARD
from opencat.imu import imu_sample, nyboard_line
from opencat.motion import TRANSFORM_SPEED, frame_time_s, move_time_s
from opencat.postures import POSTURES, UNSHIFTED, posture, posture_shift
from opencat.protocol import FRAME_BYTES, int8_values
from opencat.skills import MIRROR_P, mirror
from opencat.versions import BIBOARD_GB_QUERY_SINCE, gyro_state_line

from .rules import COMMAND_MOVES, INDEXED_SPEED, Message, StoredSkill, skill_of_array


class Reactions:
    """The handlers of :class:`~bittle.virtual.board.Board` (its state: see ``Board.__init__``)."""

    def _transform(self, target: np.ndarray, t: float, kind: str, speed: float = TRANSFORM_SPEED) -> float:
        """A blocking eased move from the current angles to ``target``; when it is done.

        A command's own move (an ``L`` frame, a posture, the rest: ``speed`` TRANSFORM_SPEED) takes what the firmware
        model says a frame takes, :func:`opencat.motion.frame_time_s` (the wire, the read delay, the passes),
        from when the host wrote it or, if the board was busy then, from when it was free: the rule the sweep's
        board plant and the replay's dry run use, so the echo comes when the plant has finished the move. A move
        inside a command (an indexed move, at ``speed`` 4) takes its passes from ``t``.
        """
        now = self.motion.angles(t)
        start = self.current if now is None else now
        if speed == TRANSFORM_SPEED:
            begin = max(self._sent, self._busy_until) if kind in COMMAND_MOVES else t
            done = begin + float(frame_time_s(start, target, self.model))
            done = max(done, t)
        else:
            begin = t
            model = dataclasses.replace(self.model, speed_ratio=speed)
            done = t + float(move_time_s(start, target, model))
        self.motion.move(begin, target, speed, kind)
        self.playing = None
        self.current = np.asarray(target, dtype=int).copy()
        self._busy_until = done
        self._move_began = begin
        return done

    def _args(self, token: str, raw: bytes) -> bytes:
        if "A" <= token <= "Z":
            return raw[:-1] if raw.endswith(b"~") else raw
        args = raw[:-1] if raw.endswith(b"\n") else raw
        if self.rules.strips_line_ends:
            args = args.rstrip(b"\r\n").lstrip(b" ")
        return args

    def _handle(self, token: str, raw: bytes, t: float) -> None:
        self._dispatch(token, raw, t)
        if self.reboot_on_token == token:
            self.reboot_on_token = None
            self._reboot_after(max(t, self._busy_until))

    def _dispatch(self, token: str, raw: bytes, t: float) -> None:
        if token != "L":
            self._last_echo = None
        args = self._args(token, raw)
        message = Message(t, token, args, self.gyro_on)
        self.messages.append(message)
        if self.after_rest and token != "c":  # the command after a rest (or calibration) turns balance back on
            self.after_rest = False
            self.gyro_on = True
            self._say("G", t)
        if self.paused and token != "p":
            self.paused = False
            self._say("p", t)
        echo = self._gyro(token, args, t)
        if echo is not None:
            self._say(echo, t)
            return
        if token == "K":
            message.skill = int8_values(args)
        handler = {
            "?": self._query,
            "k": self._skill,
            "K": self._skill_data,
            "d": lambda a, at: self._rest(at),
            "L": lambda a, at: self._frame(a, raw, at, message),
            "i": lambda a, at: self._indexed_ascii(token, a, at),
            "m": lambda a, at: self._indexed_ascii(token, a, at),
            "I": lambda a, at: self._indexed_binary(token, a, at),
            "M": lambda a, at: self._indexed_binary(token, a, at),
            "j": self._joints,
            "v": self._attitude,
            "V": self._imu_toggle,
            "p": self._pause,
            "c": self._calibrate,
            "s": lambda a, at: self._say("saved", at) or self._say("s", at),
            "a": lambda a, at: self._say("aborted", at) or self._say("a", at),
        }.get(token)
        if handler is not None:
            handler(args, t)
        elif token in self.extra:
            for line in self.extra[token](t, args):
                self._say(line, t)
            self._say(token, t)
        else:
            self.counters.unknown_tokens += 1
            self._say(token, t)  # reaction(): the default case, then the echo of the token as it came

    def _reboot_after(self, t: float) -> None:
        """A reset once the command is done at ``t``: what it printed by then is printed, then the banner."""
        said = [item for item in self._outbox if item[0] <= t]
        self.boot(t, 0.0)
        self._outbox = said + self._outbox

    def _gyro(self, token: str, args: bytes, t: float) -> str | None:
        """Gyro commands by firmware; the echo, or None if ``token`` is not a gyro command here."""
        ident = self.identity
        if ident.gyro_toggle:
            if token == "G":
                self.gyro_on = not self.gyro_on
                return "G" if self.gyro_on else "g"
            if token == "g":  # fineness, whatever the arguments
                self.fine = not self.fine
                return "G" if self.fine else "g"
            return None
        if self.rules.name == NYBOARD:  # before the G token: g toggles the gyro
            if token == "g":
                self.gyro_on = not self.gyro_on
                return "G" if self.gyro_on else "g"
            return None
        if token != "g":
            return None
        if not args:
            self.gyro_on = not self.gyro_on
            return "G" if self.gyro_on else "g"
        echo = "g"
        text = args.decode("latin-1")
        for c in text:
            if c in "bB" and not self.faults.gb_ignored:
                self.gyro_on = c == "B"
            elif c == "P":  # C_PRINT: print the 6-axis data continuously
                self.imu_printing = True
            elif c == "p":  # C_PRINT_OFF: print it once, then no more
                self.imu_printing = False
                self._attitude_line(t)
            elif c in "fF":
                self.fine = c == "F"
                echo = "G" if self.fine else "g"
        if "?" in text or ident.date < BIBOARD_GB_QUERY_SINCE:
            self._say(gyro_state_line(self.gyro_on, self.fine, self.imu_printing), t)
        return echo

    def _query(self, args: bytes, t: float) -> None:
        if not self.faults.answer_query:
            return
        self._say(self.identity.model, t)
        self._say(self.identity.version, t)
        self._say("?", t)

    def _skill(self, args: bytes, t: float) -> None:
        name = args.decode("latin-1")
        if name in POSTURES:
            target = posture(name).astype(float)
            if name not in UNSHIFTED:
                target = np.trunc(target + posture_shift(self.rules.name, self.rng))
            done = self._transform(target.astype(int), t, "k")
            self._say("k", done)
            return
        right = name.endswith("R")  # a right turn is the left one mirrored (lookupAddressByName, mirror())
        skill = self.gaits(name[:-1] + "L" if right else name)
        if skill is None:
            self.counters.unknown_skills += 1
            self._say(f"?{name}", t)  # lookupAddressByName(): key not found
            self._say("k", t)
            return
        if right or (not name.endswith("L") and self.rng.random() < MIRROR_P[self.rules.name]):
            frames, (roll, pitch) = mirror(skill.frames, (skill.roll, skill.pitch))
            skill = dataclasses.replace(skill, name=name, frames=frames, roll=int(roll), pitch=int(pitch))
        self._play(skill, t, "k")

    def _play(self, skill: StoredSkill, t: float, echo: str) -> None:
        into = self.motion.play(max(t, self._busy_until), skill, self.gyro_on)
        t = max(t, self._busy_until)
        self.current = self.current.copy()
        self.current[8:16] = np.rint(skill.frames[0]).astype(int)  # where the gait starts (its later frames are the
        self.playing = skill  # motion's: the next move's time is reckoned from here)
        self._busy_until = t + into
        self._say(echo, t + into)

    def _skill_data(self, args: bytes, t: float) -> None:
        skill = skill_of_array("tmp", args)
        if isinstance(skill, str):
            self._say(skill, t)
            self._say(self.rules.skill_data_echo, t)
            return
        self._play(skill, t, self.rules.skill_data_echo)

    def _rest(self, t: float, echo: bool = True) -> None:
        target = np.trunc(posture("rest") + posture_shift(self.rules.name, self.rng)).astype(int)
        done = self._transform(target, t, "d")
        self.motion.rest(done)
        self.gyro_on = False
        self.after_rest = True
        if echo:
            self._say("g", done)
            self._say("d", done)

    def _frame(self, args: bytes, raw: bytes, t: float, message: Message) -> None:
        c = self.counters
        frames = max(1, (1 + len(raw)) // FRAME_BYTES)
        message.frames = frames
        c.frames_received += frames
        c.frames_merged += frames - 1
        c.frames_played += 1
        angles = int8_values(args[:N_JOINTS])
        if len(angles) < N_JOINTS:
            c.frames_cut_short += 1
        target = np.array(angles + list(self.current[len(angles) :]), dtype=int)
        if self._last_echo is not None:
            c.host_wait_s += max(0.0, self._sent - self._last_echo)
        done = self._transform(target, t, "L")
        self.move_s.append(done - self._move_began)
        self._last_echo = done
        self._frames += 1
        n = self._frames
        if self.on_frame is not None:
            self.on_frame(n)
        if self.faults.reset_after_frames is not None and n == self.faults.reset_after_frames:
            self.boot(t, 0.0)  # a brown-out: the board restarts at once and prints its banner
            return
        if not self.faults.echo_frames or n in self.faults.drop_echoes:
            c.echoes_dropped += 1
            return
        self._say("L", done)

    def _indexed_ascii(self, token: str, args: bytes, t: float) -> None:
        numbers = [int(v) for v in re.findall(rb"-?\d+", args)]
        self._indexed(list(zip(numbers[::2], numbers[1::2], strict=False)), t, token)

    def _indexed_binary(self, token: str, args: bytes, t: float) -> None:
        values = int8_values(args)
        self._indexed(list(zip(values[::2], values[1::2], strict=False)), t, token)

    def _indexed(self, pairs: list[tuple[int, int]], t: float, token: str) -> None:
        target = self.current.copy()
        done = t
        for joint, angle in pairs:
            if 0 <= joint < N_JOINTS:
                target[joint] = angle
                if token in "mM":  # sequential: one joint at a time
                    done = self._transform(target.copy(), done, token)
        if pairs:
            done = self._transform(target, done, token, INDEXED_SPEED)
        self._say(token, done)

    def _joints(self, args: bytes, t: float) -> None:
        now = self.motion.angles(t)
        angles = self.current if now is None else np.rint(now).astype(int)
        text = args.decode("latin-1").strip()
        if text.lstrip("-").isdigit() and 0 <= int(text) < N_JOINTS:
            self._say(f"={angles[int(text)]}", t)
        else:
            self._say("=" + "".join(f"{i}\t" for i in range(N_JOINTS)), t)
            self._say("".join(f"{int(a)},\t" for a in angles), t)
        self._say("j", t)

    def _attitude(self, args: bytes, t: float) -> None:
        imu = self.motion.attitude()
        pitch, roll = imu if imu is not None else (0.0, 0.0)
        self._say(nyboard_line(pitch, roll), t)  # print6Axis(): ypr[1], ypr[2]
        self._say("v", t)

    def _imu_toggle(self, args: bytes, t: float) -> None:
        """NyBoard ``V`` (T_VERBOSELY_PRINT_GYRO): print at every IMU read, or stop; echoed ``V``."""
        if self.rules.name == NYBOARD:
            self.imu_printing = not self.imu_printing
        else:
            self.counters.unknown_tokens += 1
        self._say("V", t)

    def _attitude_line(self, t: float) -> None:
        """One IMU line now, as the board's print6Axis() prints it (nothing without a body or an IMU)."""
        if self.last_imu is not None and self.has_imu:
            (roll, pitch, yaw), accel = self.last_imu
            self._say(imu_sample(self.rules.name, roll, pitch, yaw, accel), t)

    def _pause(self, args: bytes, t: float) -> None:
        if self.paused:  # resumed (printed "p" above when it was paused)
            return
        self.paused = True
        self.playing = None
        self.motion.rest(t)  # pwm.shutServos()
        self._say("P", t)

    def _calibrate(self, args: bytes, t: float) -> None:
        self.gyro_on = False
        self.after_rest = True
        numbers = [int(v) for v in re.findall(rb"-?\d+", args)]
        done = self._transform(posture("calib"), t, "c") if not numbers else t
        self._say("c", done)
