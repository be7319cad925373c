"""nhfmu analyze: the JSON fields and the one-line errors."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

import nhfmu


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "nhfmu.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_analyze_json_headline():
    out = run("analyze", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["flutter_load"] == pytest.approx(76.33797, abs=1e-5)
    assert data["divergence_load"] == pytest.approx(108.9157, abs=1e-4)
    assert data["stable"] is False and data["equilibrium"] == [0.0, 0.0, 0.0]
    assert len(data["eigenvalues"]) == 4
    assert data["hopf"]["omega"] == pytest.approx(1.01923, abs=1e-5)
    assert data["hopf"]["type"] == "supercritical"
    assert data == json.loads(json.dumps(nhfmu.analyze(nhfmu.default_parameters())))


def test_analyze_overrides():
    data = json.loads(run("analyze", "--json", "--set", "ci=0", "--set", "F=50").stdout)
    assert data["flutter_load"] == pytest.approx(76.2073, abs=1e-4)
    assert data["stable"] is True and data["hopf"] is None
    data = json.loads(
        run(
            "analyze", "--json", "--bars", "3", "--set", "m[1]=2", "--set", "constraint=violin"
        ).stdout
    )
    assert data["N"] == 3 and data["constraint"] == "violin" and data["parameters"]["m[1]"] == 2.0


def test_preset_uniform_rod_then_set():
    """--preset uniform-rod gives each bar J = m l^2 / 12, --set changes one after it; the
    rotary inertia moves the flutter load (3.937921 with point masses)."""
    from nhfmu.physics.parameters import uniform_rod

    out = run("analyze", "--json", "--bars", "3", "--preset", "uniform-rod", "--set", "J[3]=0.01")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    rod = (1 / 3) * (1 / 3) ** 2 / 12
    assert [data["parameters"][f"J[{i}]"] for i in (1, 2, 3)] == pytest.approx([rod, rod, 0.01])
    expected = nhfmu.analyze(uniform_rod(3, **{"J[3]": 0.01}))["flutter_load"]
    assert data["flutter_load"] == expected
    assert abs(data["flutter_load"] - 3.937921) > 1e-4


@pytest.mark.parametrize(
    "setting, name",
    [
        ("m[1]=-2", "m[1]"),
        ("J[2]=-0.1", "J[2]"),
        ("foo=1", "foo"),
        ("beta0=3", "beta0"),
        ("constraint=wheel", "constraint"),
    ],
)
def test_bad_input_exits_with_one_line(setting, name):
    out = run("analyze", "--set", setting)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]


def test_statespace_without_equilibrium_is_a_one_line_error(tmp_path):
    out = run(
        "statespace", "--set", "beta0=0.1", "--set", "F=150", "--out", str(tmp_path / "x.json")
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "fold of the equilibria" in lines[0]


ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = re.compile(r"( *)```\n *\$ (nhfmu [^\n]*)\n(.*?)```", flags=re.S)
#: the pages with '$ nhfmu ...' examples (README.md and docs/*.md, found, not listed)
EXAMPLE_PAGES = [
    str(p.relative_to(ROOT))
    for p in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    if EXAMPLE.search(p.read_text())
]


def test_the_command_examples_are_found():
    assert "docs/command-line.md" in EXAMPLE_PAGES and len(EXAMPLE_PAGES) >= 1


@pytest.mark.parametrize("page", EXAMPLE_PAGES)
def test_page_examples_print_what_the_cli_prints(page):
    """Every '$ nhfmu ...' example of the page, with the lines it shows, is what the command
    prints (stdout and stderr)."""
    import shlex
    import textwrap

    examples = EXAMPLE.findall((ROOT / page).read_text())
    assert examples
    for _, command, shown in examples:
        out = run(*shlex.split(command)[1:])
        assert (out.stdout + out.stderr).strip() == textwrap.dedent(shown).strip(), command


FIG7_LOWER = ["--bars", "7", "--set", "k[1]=1", "--set", "loading=spring", "--set", "Delta=0.015"]
FIG7_LOWER += ["--set", "ci=1.5", "--set", "ce=0"]  # Fig. 7's damping (nhfmu/figures/equilibria.py)


def test_equilibria_json_of_fig7_with_beta0_half_pi():
    out = run(
        "equilibria",
        "--json",
        *FIG7_LOWER,
        "--set",
        "beta0=pi/2",
        "--X",
        "0",
        "--max-hinge-rotation",
        "pi",
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    found, searched = result["equilibria"], result["searched"]
    assert searched["max_hinge_rotation"] == pytest.approx(math.pi) and not searched["unique"]
    assert searched["max_reaction"] == pytest.approx(7 * math.pi)  # k_N pi / (l_N sin beta0)
    assert len(found) == 16 and all(set(e) == {"theta", "X", "reaction", "stable"} for e in found)
    assert found[0]["reaction"] == pytest.approx(2.8744, abs=1e-4) and found[0]["X"] == 0.0
    assert found[0]["theta"][0] == pytest.approx(-found[1]["theta"][0])  # a mirror pair
    assert all(e["stable"] is False for e in found)


def test_equilibria_beyond_one_turn_and_the_range_searched():
    """The issue's case: the violin bow's one equilibrium, its second hinge turned by 6.14 rad
    (the one-turn search printed none); the skate's, every one wound, within the range the
    output states (by default reactions up to twice the load, F = 83.9718)."""
    out = run("equilibria", "--set", "constraint=violin", "--set", "beta0=0.3")
    lines = out.stdout.splitlines()
    assert out.returncode == 0 and lines[0].startswith("1 equilibrium at X = 0 (violin")
    assert lines[0].endswith("searched: the unique equilibrium at any winding")
    assert lines[1].startswith("  #1: theta = [-0.519510, 5.623265], reaction p = 87.8976: stable")
    out = run("equilibria", "--json", "--set", "beta0=0.3")
    result = json.loads(out.stdout)
    assert result["searched"]["max_reaction"] == pytest.approx(2 * 83.971767)
    reactions = [e["reaction"] for e in result["equilibria"]]
    assert len(reactions) == 9 and max(map(abs, reactions)) <= 2 * 83.971767
    assert min(map(abs, reactions)) == pytest.approx(86.5749, abs=1e-4)
    text = run("equilibria", "--set", "beta0=0.3").stdout
    assert "reaction |p| <= 167.944" in text and "--max-reaction" in text


@pytest.mark.parametrize(
    "command, name",
    [
        (["analyze", "--set", "beta0=pi/2"], "beta0"),  # the dynamics keep the open interval
        (["equilibria", "--set", "constraint=violin", "--set", "beta0=pi/2"], "beta0"),
        (["equilibria", "--set", "beta0=1.6"], "beta0"),
        (["figures", "--only", "99"], "--only"),
        (["figures", "--scheduler", "localhost"], "--scheduler"),
        (["animate", "--duration", "-1"], "--duration"),
        (["animate", "--out", "column.mp4"], "--out"),  # at once, not after the frames are drawn
        (["analyze", "--set", "N=3"], "--bars"),  # --set N would keep the N = 2 defaults
        (["system", "--out", "loop.txt"], ".ssp"),
        (["system", "--container", "--out", "loop.ssp"], ".fmu"),
        (["system", "--t-on", "-1"], "--t-on"),
        # the option the user typed, not the library's name for it
        (["animate", "--step", "0"], "parameter --step = 0.0"),
        (["animate", "--fps", "0"], "parameter --fps = 0"),
        (["analyze", "--bars", "0"], "parameter --bars = 0"),
        (["build", "--bars", "0"], "parameter --bars = 0"),
        (["equilibria", "--X", "nan"], "parameter --X = nan"),
        (["equilibria", "--max-reaction", "0"], "parameter --max-reaction = 0.0"),
        (["equilibria", "--max-hinge-rotation", "0"], "parameter --max-hinge-rotation"),
        (["controller", "--q-diag", "1", "2"], "--q-diag: Q is invalid"),
        (["controller", "--r", "1", "2"], "--r: R is invalid"),
        (["controller", "--alpha", "-1"], "--alpha: alpha = -1.0"),
        (["controller", "--input", "torque[9]"], "--input: input 'torque[9]'"),
        (["system", "--input", "F_in", "F_in"], "--input: inputs"),
    ],
)
def test_paper_commands_refuse_bad_input_in_one_line(command, name, capsys):
    from nhfmu.cli import main

    assert main(command) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and name in lines[0], lines
    for internal in ("frame_step", "parameter N ", "parameter X ", "max_reaction"):
        assert internal not in lines[0]


def test_an_unwritable_out_path_is_one_line_naming_the_option(tmp_path, capsys, monkeypatch):
    from nhfmu.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "column.mat").write_text("")  # a file where --out wants a folder
    assert main(["statespace", "--out", "column.mat/x.mat"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "(--out column.mat/x.mat)" in lines[0], lines
    assert main(["figures", "--only", "11", "--fmu-dir", "column.mat/fmus"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "(--fmu-dir column.mat/fmus)" in lines[0], lines


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".json"])
def test_statespace_names_the_path_it_cannot_write_in_every_format(suffix, tmp_path, capsys):
    """A folder where the file should be: the one line names the path and --out, whatever the
    format (scipy's savemat, given the path, said only 'Reader needs file name or open
    file-like object')."""
    from nhfmu.cli import main

    out = tmp_path / f"x{suffix}"
    out.mkdir()
    assert main(["statespace", "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and f"'{out}' (--out {out})" in lines[0], lines


@pytest.mark.parametrize(
    "options, message",
    [
        (["--fmi", "4"], "--fmi 4 is invalid: allowed 2 (FMI 2.0) or 3 (FMI 3.0)"),
        (["--platforms", "vax"], "--platforms vax is invalid: allowed host, all"),
        (["--fmi", "3"], "--fmi and --platforms build the native FMU: add --native"),
    ],
)
def test_build_names_an_invalid_value_before_a_missing_native(options, message, capsys):
    from nhfmu.cli import main

    assert main(["build", *options]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_counts_agree_with_their_nouns():
    from nhfmu._text import counted
    from nhfmu.errors import ParameterError

    assert [counted(n, "equilibrium", "equilibria") for n in (0, 1, 2)] == [
        "0 equilibria",
        "1 equilibrium",
        "2 equilibria",
    ]
    assert counted(1, "cycle") == "1 cycle" and counted(3, "cycle") == "3 cycles"
    with pytest.raises(ParameterError, match=r"allowed 1 value, one per bar \(N = 1\)"):
        nhfmu.default_parameters(1).replace({"m": [1.0, 2.0]})


def test_version_is_the_package_s():
    """One source: nhfmu.__version__, which pyproject.toml reads (the installed metadata)."""
    import importlib.metadata
    import re
    from pathlib import Path

    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"nhfmu {nhfmu.__version__}"
    assert importlib.metadata.version("nhfmu") == nhfmu.__version__
    pyproject = (Path(__file__).resolve().parents[1] / "pyproject.toml").read_text()
    assert re.search(r'^dynamic = \["version"\]', pyproject, flags=re.M)
    assert not re.search(r'^version = "', pyproject, flags=re.M)  # written nowhere else
    assert 'version = {attr = "nhfmu.__version__"}' in pyproject


def test_every_out_option_says_it_creates_missing_folders():
    import argparse

    from nhfmu.cli import build_parser

    commands = next(
        a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)
    ).choices
    with_out = []
    for name, parser in commands.items():
        for action in parser._actions:
            if "--out" in action.option_strings:
                with_out.append(name)
                assert "created if missing" in action.help, name
    assert sorted(with_out) == sorted(
        ["build", "statespace", "demo", "figures", "animate", "controller", "system"]
    )


def test_build_driven_makes_the_fmu_the_page_snippet_opens(tmp_path, monkeypatch):
    """``nhfmu build --driven`` writes fmus/NonholonomicDriven_N2.fmu, and the driven-column
    snippet of docs/cosimulation.md runs on it as printed."""
    import numpy as np

    monkeypatch.chdir(tmp_path)
    from nhfmu.cli import main

    assert main(["build", "--driven"]) == 0
    page = (ROOT / "docs" / "cosimulation.md").read_text()
    section = page[page.index("### The driven column FMU (Sec. 7)") :]
    assert "nhfmu build --driven" in section[: section.index("```python")]
    (snippet,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)[:1]
    assert '"fmus/NonholonomicDriven_N2.fmu"' in snippet
    scope = {}
    exec(snippet, scope)
    res = scope["res"]
    assert res["time"][-1] == pytest.approx(20.0) and np.all(np.isfinite(res["X"]))
    assert np.ptp(res["X"]) > 0  # the imposed bending moves the block


def test_animate_writes_a_gif(tmp_path):
    from PIL import Image

    gif = tmp_path / "motion.gif"
    out = run("animate", "--duration", "4", "--step", "0.5", "--out", str(gif))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(gif)
    assert Image.open(gif).n_frames == 9


def test_figures_command_writes_and_prints(tmp_path, capsys):
    from nhfmu.cli import main

    assert (
        main(
            [
                "figures",
                "--only",
                "ziegler",
                "8",
                "--quick",
                "--scheduler",
                "serial",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "Fig. 8" in text and "Fig. 10" in text and "0.770566   (paper: 0.771)" in text
    assert (tmp_path / "fig10_ziegler_paradox_flutter_load_maps.png").stat().st_size > 20_000
    assert "fig08_eigenvalues_vs_load_undamped.png" in (tmp_path / "gallery.md").read_text()


def _commands():
    import argparse

    from nhfmu.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_the_command_line_page_lists_every_option():
    """Each command's option table on docs/command-line.md names exactly the options argparse
    knows for it (the build table lacked --fmi and --platforms)."""
    page = (ROOT / "docs" / "command-line.md").read_text()
    _, commands = _commands()
    for name, parser in commands.items():
        section = page.split(f"## `nhfmu {name}` —", 1)[1].split("\n## ", 1)[0]
        table = section.split("| option | meaning |", 1)[1].split("\n\n", 1)[0]
        listed = set()
        for row in table.strip().splitlines()[1:]:
            listed |= set(re.findall(r"--[A-Za-z][a-z-]*", row.split(" | ")[0]))
        known = {o for a in parser._actions for o in a.option_strings if o.startswith("--")}
        assert listed == known - {"--help"}, name


def test_help_is_plain_text():
    """--help prints docstrings and help strings as they are: no RST or Markdown markup."""
    parser, commands = _commands()
    for name, p in {"nhfmu": parser, **commands}.items():
        text = p.format_help()
        assert not re.search(r"`|\*\*|:[a-z]+:`|\[[^\]]*\]\(", text), (name, text)


def test_what_the_commands_write_by_default_is_not_left_untracked():
    """The files and folders the commands write with their defaults, in a checkout's root, are
    ignored by git (figures/ and closed_loop.ssp showed as untracked after the README's
    commands); the committed figures of the docs stay tracked."""
    import shutil

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    _, commands = _commands()
    #: a file the commands write into each default folder
    into = {
        "fmus": "fmus/LqrController_N2.fmu",
        "figures": "figures/gallery.md",
        "cosim/output": "cosim/output/limit_cycles.png",
    }
    defaults = {
        action.default
        for command in commands.values()
        for action in command._actions
        if "--out" in action.option_strings and action.default
    }
    folders = {d for d in defaults if "." not in d}
    assert folders == set(into)
    # system's defaults (--container: .fmu) and the README's statespace example
    written = (defaults - folders) | set(into.values())
    written |= {"closed_loop.ssp", "closed_loop.fmu", "column.mat"}
    out = subprocess.run(
        ["git", "check-ignore", "--no-index", "--verbose", "--non-matching", *sorted(written)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    unignored = [line.split("\t")[1] for line in out.stdout.splitlines() if line.startswith("::")]
    assert not unignored, unignored
    tracked = subprocess.run(
        ["git", "check-ignore", "--no-index", "docs/figures/gallery.md", "docs/limit_cycles.png"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert tracked.returncode == 1 and tracked.stdout == ""  # none of them ignored
