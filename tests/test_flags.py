"""robotfb.cli.flags: which options the command line gave, options that need another, and
``--json``'s stdout kept for the document (a small Typer app through CliRunner)."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from typer.testing import CliRunner

from robotfb.cli.common import JsonOpt, _user_errors
from robotfb.cli.flags import echo_json, given, only_with

app = typer.Typer()


@app.command()
def cmd(
    margin: Annotated[float, typer.Option("--margin")] = 0.1,
    suggest: Annotated[bool, typer.Option("--suggest")] = False,
    json_out: JsonOpt = False,
) -> None:
    with _user_errors():
        only_with("--suggest", suggest, "margin")
        print("chatter of a plugin")
        if json_out:
            echo_json(json.dumps({"margin": margin, "given": given("margin")}))
        else:
            typer.echo(f"margin {margin} given {given('margin')}")


def test_given_tells_a_command_line_value_from_the_default():
    r = CliRunner().invoke(app, ["--suggest"])
    assert r.exit_code == 0 and "margin 0.1 given None" in r.stdout
    r = CliRunner().invoke(app, ["--suggest", "--margin", "0.1"])  # the default's value, given
    assert r.exit_code == 0 and "margin 0.1 given --margin" in r.stdout


def test_an_option_without_the_one_it_needs_is_refused():
    r = CliRunner().invoke(app, ["--margin", "0.5"])
    assert r.exit_code == 2
    assert r.stderr.startswith("error: --margin only applies with --suggest")
    assert CliRunner().invoke(app, []).exit_code == 0  # not given: nothing to refuse


def test_json_stdout_holds_the_document_alone_and_is_restored():
    r = CliRunner().invoke(app, ["--suggest", "--margin", "2", "--json"])
    assert r.exit_code == 0
    assert json.loads(r.stdout) == {"margin": 2.0, "given": "--margin"}
    assert "chatter of a plugin" in r.stderr
    r = CliRunner().invoke(app, ["--suggest"])  # the next command prints to stdout again
    assert "chatter of a plugin" in r.stdout
