#!/usr/bin/env bash
# Leak and memory-error check of the packed FMU under valgrind (memcheck), driven by the
# plain C importer tests/leaks/driver.c, which dlopens binaries/linux64/ReflexStance.so:
#   10,000 instantiate/free cycles, 300 full init/step/terminate/free cycles, 300
#   get/set/serialize/deserialize FMU-state cycles, 8 instances in 8 threads (compared bit
#   for bit with a sequential run).
# Every run must end with zero errors and nothing definitely, indirectly or possibly lost
# (valgrind --error-exitcode); the summaries are printed.
#
#   tests/leaks/run.sh            (counts: INSTANTIATE=10000 LIFECYCLE=300 STATE=300 THREADS=8)
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${INSTANTIATE:=10000}" "${LIFECYCLE:=300}" "${STATE:=300}" "${THREADS:=8}"

fmu=target/fmu/ReflexStance.fmu
[[ -f "$fmu" ]] || cargo run --release --quiet -- pack
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$fmu" "$work" > "$work/args" <<'PY'
import re, sys, zipfile
zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])
xml = open(f"{sys.argv[2]}/modelDescription.xml").read()
guid = re.search(r'guid="([^"]+)"', xml).group(1)
vr = {m.group(1): m.group(2) for m in re.finditer(r'<ScalarVariable[^>]*name="([^"]+)"[^>]*valueReference="(\d+)"', xml)}
print(guid, vr["M_p"], vr["theta"])
PY
read -r guid vr_m_p vr_theta < "$work/args"
gcc -std=c11 -O1 -g -Wall -Werror -D_POSIX_C_SOURCE=200809L -Itests/c tests/leaks/driver.c -o "$work/driver" -ldl -lpthread
lib="$work/binaries/linux64/ReflexStance.so"

status=0
for run in "instantiate $INSTANTIATE" "lifecycle $LIFECYCLE" "state $STATE" "threads $THREADS"; do
    set -- $run
    log="$work/valgrind-$1.log"
    start=$(date +%s)
    if valgrind --tool=memcheck --leak-check=full --show-leak-kinds=definite,indirect,possible \
        --errors-for-leak-kinds=definite,indirect,possible --error-exitcode=99 --log-file="$log" \
        "$work/driver" "$lib" "$guid" "$vr_m_p" "$vr_theta" "$1" "$2"; then
        verdict=ok
    else
        verdict=FAILED; status=1
        cat "$log"
    fi
    echo "== $1 x $2: $verdict ($(( $(date +%s) - start )) s under valgrind)"
    grep -E "ERROR SUMMARY|definitely lost|indirectly lost|possibly lost|still reachable|All heap blocks|total heap usage" "$log" | sed 's/^==[0-9]*== /   /'
done

# The FMI 3.0 FMU (same library, the fmi3* functions): lifecycles with a fall (early
# return) and a state round trip through bytes, and threads at once, each bit-identical
# to the single-threaded run (tests/leaks/driver3.c).
fmu3=target/fmu/fmi3/ReflexStance.fmu
mkdir -p "$work/fmi3" && (cd "$work/fmi3" && unzip -q "$OLDPWD/$fmu3")
token=$(grep -o 'instantiationToken="[^"]*"' "$work/fmi3/modelDescription.xml" | cut -d'"' -f2)
vr3() { grep -o "name=\"$1\" valueReference=\"[0-9]*\"" "$work/fmi3/modelDescription.xml" | grep -o '[0-9]*"$' | tr -d '"'; }
gcc -std=c11 -O1 -g -Wall -Werror -D_POSIX_C_SOURCE=200809L tests/leaks/driver3.c -o "$work/driver3" -ldl -lpthread
for run in "lifecycle ${LIFECYCLE3:-30}" "threads $THREADS"; do
    set -- $run
    log="$work/valgrind3-$1.log"
    start=$(date +%s)
    if valgrind --tool=memcheck --leak-check=full --show-leak-kinds=definite,indirect,possible \
        --errors-for-leak-kinds=definite,indirect,possible --error-exitcode=99 --log-file="$log" \
        "$work/driver3" "$work/fmi3/binaries/x86_64-linux/ReflexStance.so" "$token" "$(vr3 M_p)" "$(vr3 theta)" "$1" "$2"; then
        verdict=ok
    else
        verdict=FAILED; status=1
        cat "$log"
    fi
    echo "== fmi3 $1 x $2: $verdict ($(( $(date +%s) - start )) s under valgrind)"
    grep -E "ERROR SUMMARY|definitely lost|indirectly lost|possibly lost|All heap blocks|total heap usage" "$log" | sed 's/^==[0-9]*== /   /'
done

# ReflexAnkle.fmu (the same library's second model), fewer cycles: the driver's
# "push" goes to du_sol (full soleus drive), the output read is M_mus.
ankle=target/fmu/ReflexAnkle.fmu
mkdir -p "$work/ankle"
python3 - "$ankle" "$work/ankle" > "$work/ankle/args" <<'PY'
import re, sys, zipfile
zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])
xml = open(f"{sys.argv[2]}/modelDescription.xml").read()
guid = re.search(r'guid="([^"]+)"', xml).group(1)
vr = {m.group(1): m.group(2) for m in re.finditer(r'<ScalarVariable[^>]*name="([^"]+)"[^>]*valueReference="(\d+)"', xml)}
print(guid, vr["du_sol"], vr["M_mus"])
PY
read -r guid vr_in vr_out < "$work/ankle/args"
for run in "instantiate $(( INSTANTIATE / 5 ))" "lifecycle $(( LIFECYCLE / 3 ))" "state $(( STATE / 3 ))" "threads $THREADS"; do
    set -- $run
    log="$work/valgrind-ankle-$1.log"
    if valgrind --tool=memcheck --leak-check=full --show-leak-kinds=definite,indirect,possible \
        --errors-for-leak-kinds=definite,indirect,possible --error-exitcode=99 --log-file="$log" \
        "$work/driver" "$work/ankle/binaries/linux64/ReflexAnkle.so" "$guid" "$vr_in" "$vr_out" "$1" "$2"; then
        verdict=ok
    else
        verdict=FAILED; status=1
        cat "$log"
    fi
    echo "== ReflexAnkle $1 x $2: $verdict"
    grep -E "ERROR SUMMARY|definitely lost|All heap blocks|total heap usage" "$log" | sed 's/^==[0-9]*== /   /'
done
exit $status
