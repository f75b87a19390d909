"""``demwf list`` and ``demwf params``: what can be run, with which parameters."""

from __future__ import annotations

from demwf import experiments
from demwf.cli.common import fmt


def cmd_list(args) -> int:
    for exp in experiments.all_experiments():
        print(f"{exp.name:14s} {exp.title}")
    return 0


def cmd_params(args) -> int:
    exp = experiments.get(args.experiment)
    print(f"{exp.name}: {exp.title}")
    print(f"{'name':16s} {'unit':8s} {'default':>10s}  {'allowed':22s} description")
    for p in exp.params:
        default = "derived" if p.default is None else fmt(p.default)
        print(f"{p.name:16s} {p.unit:8s} {default:>10s}  {p.range_text():22s} {p.doc}")
    return 0


def add(sub) -> None:
    sub.add_parser("list", help="list the experiments").set_defaults(func=cmd_list)
    p = sub.add_parser("params", help="parameters of an experiment: unit, default, allowed range")
    p.add_argument("experiment")
    p.set_defaults(func=cmd_params)
