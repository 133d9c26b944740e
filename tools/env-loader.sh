#!/usr/bin/env bash
# The roslaunch env-loader of the APES workspace:
#   <machine name="..." address="..." env-loader="/path/to/apes/tools/env-loader.sh"/>
# roslaunch runs it on that machine over ssh as
#   env ROS_MASTER_URI=<the launching roslaunch's master> /path/to/apes/tools/env-loader.sh roslaunch -c ...
# so the checkout must lie at the same path there. It sources tools/env.sh of its own checkout, then runs its
# arguments (exec "$@"). ROS_MASTER_URI, ROS_HOSTNAME and ROS_IP that are set stay (tools/env.sh). When neither
# ROS_HOSTNAME nor ROS_IP is set and this runs under ssh, ROS_IP becomes the address the ssh connection came in at
# (SSH_CONNECTION's third field, IPv4 only): the launching host reached this one there, so it can reach this host's
# nodes there too; tools/env.sh alone would set ROS_HOSTNAME=localhost, which no other host can reach.
# By hand: tools/env-loader.sh env | grep ^ROS_
if [ $# -eq 0 ]; then
  echo "usage: $0 COMMAND [ARG ...]  (a roslaunch <machine env-loader>: sources tools/env.sh, then runs COMMAND)" >&2
  exit 2
fi
if [ -z "${ROS_HOSTNAME:-}" ] && [ -z "${ROS_IP:-}" ] && [ -n "${SSH_CONNECTION:-}" ]; then
  _apes_addr="$(echo "$SSH_CONNECTION" | awk '{print $3}')"
  _apes_addr="${_apes_addr#::ffff:}"  # an IPv4 address as an IPv6-mapped one
  if [[ "$_apes_addr" =~ ^[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+$ ]]; then
    export ROS_IP="$_apes_addr"
  fi
  unset _apes_addr
fi
# shellcheck disable=SC1091
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
exec "$@"
