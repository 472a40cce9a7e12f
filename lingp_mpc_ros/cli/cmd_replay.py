"""``lingp replay BAG [--rate R] [--topics ...] [--loop] [--wait-for-subscribers S]``: republish a bag with its timing and /clock."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("replay", help="republish an MCAP bag with the original timing and /clock")
    parser.add_argument("bag")
    parser.add_argument("--rate", type=float, default=None, help="speed factor (default: params/nodes.yaml /replayer rate)")
    parser.add_argument("--topics", nargs="+", default=None, help="only these topics")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument("--wait-for-subscribers", type=float, default=None, metavar="S",
                        help="before the first message, wait up to S s until every topic has a subscriber "
                             "(default: params/nodes.yaml /replayer wait_for_subscribers_s)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lingp_mpc_ros.nodes.replayer import replay

    return replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop or None,
                  wait_for_subscribers_s=args.wait_for_subscribers)
