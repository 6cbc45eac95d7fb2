"""editors/nvim_screenshot.py reads what `tmux capture-pane -e` prints: its styles, as tmux writes them."""

from nvim_screenshot import Style, apply_sgr, parse_screen


def test_truecolour_bold_and_reset() -> None:
    style = apply_sgr(Style(), "1;38;2;255;255;96")
    assert style == Style(fg=(255, 255, 96), bold=True)
    assert apply_sgr(style, "0") == Style() and apply_sgr(style, "") == Style()
    assert apply_sgr(style, "39") == Style(bold=True)


def test_underline_with_a_colour_of_its_own() -> None:
    # Neovim's diagnostic underline: `4` (or `4:3`, a curl) and `58:2::R:G:B` or `58;2;R;G;B`.
    for sequence in ("4;58;2;255;0;0", "4:3;58:2::255:0:0"):
        assert apply_sgr(Style(), sequence) == Style(underline=True, underline_colour=(255, 0, 0)), sequence
    assert not apply_sgr(Style(underline=True), "4:0").underline


def test_256_and_16_colours() -> None:
    assert apply_sgr(Style(), "38;5;196").fg == (255, 0, 0)
    assert apply_sgr(Style(), "38;5;244").fg == (128, 128, 128)
    assert apply_sgr(Style(), "31;102") == Style(fg=(205, 0, 0), bg=(0, 255, 0))


def test_a_style_runs_on_into_the_next_line() -> None:
    """tmux writes a style only where it changes, even across lines."""
    rows = parse_screen("\x1b[38;2;255;0;0mE \x1b[39mx\nE ")
    assert rows[0][0] == ("E", Style(fg=(255, 0, 0)))
    assert rows[0][2] == ("x", Style())
    assert rows[1][0] == ("E", Style())
    rows = parse_screen("\x1b[38;2;255;0;0mE\nE")
    assert rows[1][0] == ("E", Style(fg=(255, 0, 0)))
