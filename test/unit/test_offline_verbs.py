"""The `hawkeye` verbs that need no graph: `interface show` against what `ros2 interface show` prints on Jazzy for the
same installed files, and every verb's help."""

from __future__ import annotations

from pathlib import Path

import pytest

from hawkeye_tools.interface_verbs import main, show_lines

# `ros2 interface show geometry_msgs/msg/Twist` (Jazzy): the type's own comment, then each nested Vector3 a tab in,
# without its comments.
TWIST = """# This expresses velocity in free space broken into its linear and angular parts.

Vector3  linear
\tfloat64 x
\tfloat64 y
\tfloat64 z
Vector3  angular
\tfloat64 x
\tfloat64 y
\tfloat64 z
"""

# `ros2 interface show rcl_interfaces/srv/SetParameters`: a service, its separator, arrays of nested types.
SET_PARAMETERS = """# A list of parameters to set.
Parameter[] parameters
\tstring name
\tParameterValue value
\t\tuint8 type
\t\tbool bool_value
\t\tint64 integer_value
\t\tfloat64 double_value
\t\tstring string_value
\t\tbyte[] byte_array_value
\t\tbool[] bool_array_value
\t\tint64[] integer_array_value
\t\tfloat64[] double_array_value
\t\tstring[] string_array_value

---
# Indicates whether setting each parameter succeeded or not and why.
SetParametersResult[] results
\tbool successful
\tstring reason
"""


def test_show_prints_what_ros2_interface_show_prints(capsys) -> None:
    assert main(["show", "geometry_msgs/msg/Twist"]) == 0
    assert capsys.readouterr().out == TWIST
    assert "\n".join(show_lines("rcl_interfaces/srv/SetParameters")) + "\n" == SET_PARAMETERS


def test_nested_types_of_this_and_other_packages_and_comments_as_asked(tmp_path: Path) -> None:
    (tmp_path / "a_msgs" / "msg").mkdir(parents=True)
    (tmp_path / "std_msgs" / "msg").mkdir(parents=True)
    top = "# top\n\nstd_msgs/Header h  # where\nLeaf[<=3] leaves\nint8 K=1\n"
    (tmp_path / "a_msgs" / "msg" / "Top.msg").write_text(top)
    (tmp_path / "a_msgs" / "msg" / "Leaf.msg").write_text("# leaf\nint64 v\n")
    (tmp_path / "std_msgs" / "msg" / "Header.msg").write_text("# header\nstring frame_id\n")
    shown = list(show_lines("a_msgs/msg/Top", share_dirs=[tmp_path]))
    assert shown == ["# top", "", "std_msgs/Header h  # where", "\tstring frame_id", "Leaf[<=3] leaves", "\tint64 v",
                     "int8 K=1"]
    # ros2cli cuts a trailing comment one character before its text, which leaves the '#' (its own output too).
    assert list(show_lines("a_msgs/msg/Top", comments=False, share_dirs=[tmp_path])) == [
        "std_msgs/Header h  #", "\tstring frame_id", "Leaf[<=3] leaves", "\tint64 v", "int8 K=1"]
    assert list(show_lines("a_msgs/msg/Top", nested_comments=True, share_dirs=[tmp_path]))[3:5] == [
        "\t# header", "\tstring frame_id"]


def test_unknown_or_malformed_names_fail_with_a_line(capsys) -> None:
    assert main(["show", "nope_msgs/msg/Missing"]) == 1
    assert "unknown interface 'nope_msgs/msg/Missing'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="pkg/msg\\|srv\\|action/Type"):
        list(show_lines("geometry_msgs/Twist"))


def test_list_packages_package_and_proto_as_ros2_interface(capsys) -> None:
    import sys

    share = Path(sys.prefix) / "share"
    assert main(["list"]) == 0
    listed = capsys.readouterr().out.splitlines()
    messages, services = listed.index("Messages:"), listed.index("Services:")
    assert "    geometry_msgs/msg/Twist" in listed[messages:services]
    assert "    rcl_interfaces/srv/SetParameters" in listed[services:]
    assert main(["list", "-s"]) == 0 and not any("/msg/" in line for line in capsys.readouterr().out.splitlines())
    assert main(["package", "std_srvs"]) == 0  # against the installed files themselves
    assert capsys.readouterr().out.split() == sorted(f"std_srvs/srv/{f.stem}" for f in (share / "std_srvs" / "srv")
                                                     .glob("*.srv"))
    assert main(["packages", "-s"]) == 0
    packages = capsys.readouterr().out.split()
    assert "std_srvs" in packages and "std_msgs" not in packages  # std_msgs has no services
    assert main(["proto", "geometry_msgs/msg/Twist"]) == 0
    vector = "  x: 0.0\n  y: 0.0\n  z: 0.0\n"
    assert capsys.readouterr().out == f'"linear:\n{vector}angular:\n{vector}"\n'
    assert main(["proto", "std_msgs/msg/String", "--no-quotes"]) == 0 and capsys.readouterr().out == "data: ''\n"
    assert main(["package", "no_such_msgs"]) == 1 and "unknown package 'no_such_msgs'" in capsys.readouterr().err
    assert main(["proto", "std_srvs/srv/Empty"]) == 1 and "not a message type" in capsys.readouterr().err


def test_the_top_level_help_lists_every_verb_and_each_verb_has_its_own(capsys) -> None:
    from hawkeye_tools.cli import OFFLINE_VERBS, main as hawkeye

    with pytest.raises(SystemExit) as done:
        hawkeye(["--help"])
    assert done.value.code == 0
    listed = capsys.readouterr().out
    for verb in (*OFFLINE_VERBS, "topic", "node", "param"):
        assert f"\n    {verb} " in listed, verb
        try:
            code = hawkeye([verb, "--help"])
        except SystemExit as exc:
            code = exc.code
        assert code == 0, verb
        assert "usage" in capsys.readouterr().out.lower(), verb


def test_the_shell_completes_the_verbs_and_flags_of_every_verb(tmp_path: Path) -> None:
    """What `register-python-argcomplete hawkeye` has the shell ask: argcomplete's protocol, by environment."""
    import os
    import subprocess
    import sys

    out = tmp_path / "completions"

    def complete(line: str) -> set[str]:
        env = dict(os.environ, _ARGCOMPLETE="1", _ARGCOMPLETE_IFS="\n", COMP_LINE=line, COMP_POINT=str(len(line)),
                   _ARGCOMPLETE_STDOUT_FILENAME=str(out))
        done = subprocess.run([sys.executable, "-m", "hawkeye_tools.cli"], env=env, capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 0, done.stderr
        return {word.strip() for word in out.read_text().split("\n")}  # a single one ends in a space

    assert {"bag", "analyze", "config", "interface", "topic", "node", "param"} <= complete("hawkeye ")
    assert {"record", "reindex"} <= complete("hawkeye bag re")
    assert "--exclude-regex" in complete("hawkeye bag record --exclude-r")
    assert "--header-stamp" in complete("hawkeye topic hz /x --he")
    assert "--seed" in complete("hawkeye config generate --se")
    assert "--no-comments" in complete("hawkeye interface show --no")
