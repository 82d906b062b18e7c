#!/bin/sh
# HIL smoke scenario: can-utils and python-can only (no estimator code), on a real kernel's CAN.
#   scenario_smoke.sh prepare OUTDIR    on the host, before the VM boots: writes the replay log
#   scenario_smoke.sh guest OUTDIR      inside the VM (or on a gateway): HIL_CHANNEL, default vcan0
#   scenario_smoke.sh verify OUTDIR     on the host afterwards: nothing to do (checked in guest)
# Exit 0 when every check passed; each check prints "smoke: ok|FAIL <what> <measured>".
set -u
phase=$1
out=$(cd "$2" && pwd) || exit 2
ch=${HIL_CHANNEL:-vcan0}
here=$(cd "$(dirname "$0")" && pwd)

if [ "$phase" = prepare ]; then
    # 11 frames 100 ms apart: canplayer must take ~1.0 s to play them (real time).
    i=0
    while [ $i -le 10 ]; do
        printf '(%d.%06d) vcan0 2%02X#%02X\n' $((i / 10)) $((i % 10 * 100000)) "$i" "$i"
        i=$((i + 1))
    done >"$out/replay.log"
    exit 0
fi
[ "$phase" = verify ] && exit 0

fails=0
# receive-list entries on the channel; wait_more N: until there are more than N (a new peer's
# socket is bound and filtering; at most 10 s), instead of sleeping and hoping
receivers() { cat /proc/net/can/rcvlist_* 2>/dev/null | grep -c "^ *$ch "; }
wait_more() { i=0; while [ "$(receivers)" -le "$1" ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done; }
ok() { echo "smoke: ok   $*"; }
bad() { echo "smoke: FAIL $*"; fails=$((fails + 1)); }

ip -details link show "$ch" >"$out/link.txt" 2>&1 || bad "no interface $ch"
echo "smoke: $(uname -r), $(grep -c . /proc/net/can/stats 2>/dev/null) lines of /proc/net/can/stats"

# 1. cansend -> candump round trip
n0=$(receivers)
candump -L -n 3 "$ch" >"$out/roundtrip.log" &
dump=$!
wait_more "$n0"
cansend "$ch" 123#DEADBEEF && cansend "$ch" 1ABCDE23#00 && cansend "$ch" 7FF#R
wait $dump
got=$(awk '{print $3}' "$out/roundtrip.log" | tr '\n' ' ')
[ "$got" = "123#DEADBEEF 1ABCDE23#00 7FF#R " ] && ok "cansend -> candump: $got" || bad "cansend -> candump: '$got'"

# 2. canplayer plays a candump log in real time; candump -l records it
mkdir -p "$out/rec" && cd "$out/rec"
n0=$(receivers)
candump -l "$ch,200:700" &
dump=$!
cd - >/dev/null
wait_more "$n0"
canplayer -I "$out/replay.log" "$ch=vcan0"
sleep 0.3
kill $dump; wait $dump 2>/dev/null
rec=$(ls "$out"/rec/candump-*.log 2>/dev/null | head -1)
n=$(grep -c . "$rec" 2>/dev/null || echo 0)
span=$(awk -F'[()]' 'NR==1{a=$2} {b=$2} END{printf "%.3f", b-a}' "$rec" 2>/dev/null)
if [ "$n" = 11 ] && awk -v s="$span" 'BEGIN{exit !(s > 0.9 && s < 1.3)}'; then
    ok "canplayer real time: $n frames over $span s (log spans 1.000 s)"
else
    bad "canplayer real time: $n frames over '$span' s"
fi

# 3. python-can over socketcan: kernel filters, error frames, down/up, ENOBUFS, CAN FD
"${HIL_PYTHON:-python3}" "$here/smoke_bus.py" "$ch" "$out" || fails=$((fails + 1))

echo "smoke: $fails failing group(s)"
[ "$fails" = 0 ]
