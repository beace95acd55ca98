"""OpenCat framing: L frames are 18 bytes of two's-complement int8, never a byte outside +-125; echo parsing."""

import pytest

from opencat import boards, protocol, versions


def test_l_frame_is_token_16_int8_and_terminator():
    angles = [0, 1, -1, 0, 0, 0, 0, 0, 30, 30, 30, 30, -45, 85, 125, -125]
    frame = protocol.joint_frame(angles)
    assert len(frame) == 18
    assert frame[0] == ord("L") and frame[-1] == ord("~") == 126
    assert frame[1:4] == bytes([0, 1, 0xFF])  # -1 is 0xFF
    assert frame[13] == 256 - 45  # 0xD3
    assert frame[15:17] == bytes([125, 256 - 125])
    assert protocol.frame_angles(frame) == tuple(angles)


@pytest.mark.parametrize("bad", [126, -126, 127, 200])
def test_no_byte_outside_125_is_ever_encoded(bad):
    angles = [0] * 16
    angles[9] = bad
    with pytest.raises(ValueError, match=r"argument 9 must be within \+-125 .*got " + str(bad)):
        protocol.joint_frame(angles)


def test_frame_rejects_wrong_length_and_fractions():
    with pytest.raises(ValueError, match="16 joint angles .* got 8"):
        protocol.joint_frame([30] * 8)
    with pytest.raises(ValueError, match="whole number of degrees, got 30.5"):
        protocol.joint_frame([0] * 15 + [30.5])


def test_commands_bytes():
    assert protocol.QUERY == b"?\n"
    assert protocol.BALANCE == b"kbalance\n"
    assert protocol.REST == b"d\n"
    assert protocol.GYRO_TOGGLE == b"G~"
    assert protocol.GYRO_OFF_QUERY_BIBOARD == b"gb?\n"
    assert [
        protocol.echo_token(c) for c in (protocol.QUERY, protocol.BALANCE, protocol.REST, protocol.GYRO_TOGGLE)
    ] == ["?", "k", "d", "G"]


def test_ascii_commands_never_carry_a_carriage_return():
    with pytest.raises(ValueError, match="without line breaks"):
        protocol.ascii_command("k", "sit\r")
    with pytest.raises(ValueError, match="lower-case or symbol token"):
        protocol.ascii_command("L")


def test_line_buffer_keeps_partial_lines_and_drops_cr():
    buf = protocol.LineBuffer()
    assert buf.feed(b"Bitt") == []
    assert buf.feed(b"le\r\nN_250") == ["Bittle"]
    assert buf.feed(b"224\r\n?\r\n\r\n") == ["N_250224", "?"]


def test_query_reply_found_among_banner_lines():
    lines = ["Flush the serial buffer...", "Ready!", "Bittle", "N_250224", "?"]
    assert versions.parse_query_reply(lines) == ("Bittle", "N_250224")
    assert versions.parse_query_reply(["Bittle X", "B10_241013", "?"]) == ("Bittle X", "B10_241013")
    assert versions.parse_query_reply(["?"]) is None
    assert versions.parse_query_reply(["N_250224"]) is None  # a version with no model before it


def test_board_from_version():
    assert versions.board_of("N_250224") == boards.NYBOARD
    assert versions.board_of("B10_241013") == boards.BIBOARD
    assert versions.board_of("B02_230101") == boards.BIBOARD
    assert versions.board_of("Bittle") is None
    assert versions.board_of("X_250224") is None
    assert versions.board_of("N230305") == boards.NYBOARD  # NyBoard strings before 2023-03 have no underscore


@pytest.mark.parametrize(
    ("text", "board", "date"),
    [
        ("N_250224", boards.NYBOARD, 250224),
        ("N230305", boards.NYBOARD, 230305),
        ("B10_241013", boards.BIBOARD, 241013),
        ("B_250712", boards.BIBOARD, 250712),
        (" B02_230101 ", boards.BIBOARD, 230101),
    ],
)
def test_version_parsing_with_or_without_underscore(text, board, date):
    v = versions.parse_version(text)
    assert v is not None and (v.board, v.date, v.text) == (board, date, text.strip())


@pytest.mark.parametrize("text", ["Bittle", "Bittle X", "N_25022", "X_250224", "N_2502245", "?"])
def test_not_a_version(text):
    assert versions.parse_version(text) is None


def test_query_reply_without_underscore_is_a_reply():
    assert versions.parse_query_reply(["Bittle", "N230305", "?"]) == ("Bittle", "N230305")


@pytest.mark.parametrize(
    ("version", "method"),
    [
        ("N_250224", versions.GYRO_TOGGLE_METHOD),
        ("N230305", versions.GYRO_TOGGLE_METHOD),
        ("N230224", None),
        ("B10_241013", versions.GYRO_TOGGLE_METHOD),
        ("B10_241031", versions.GYRO_TOGGLE_METHOD),
        ("B10_241101", versions.GYRO_SET_METHOD),
        ("B10_250712", versions.GYRO_SET_METHOD),
    ],
)
def test_gyro_method_by_board_and_date(version, method):
    assert versions.gyro_method(versions.parse_version(version)) == method


def test_gyro_state_line():
    assert versions.gyro_balance_state("Gyro state: Balance-0 Print-0 Frequency-1") is False
    assert versions.gyro_balance_state("Gyro state: Balance-1\t Print-0\t Frequency-1") is True
    assert versions.gyro_balance_state("Balance-0") is None and versions.gyro_balance_state("g") is None
