#!/bin/bash
# The centre-of-mass damping experiment of reports/SENSITIVITY.md, section 5.
# Build a binary with com-damping.patch applied (git apply, cargo build --release),
# then: SHATTER=path/to/that/shatter com-damping-sweep.sh GAMMA R "SEEDS" "V0S" OUT
# appends "gamma R v0 seed m_max/m_tot m_2nd/m_tot N_f" per run to OUT.
g=$1; R=$2; seeds=$3; v0s=$4; out=$5
B=${SHATTER:-target/release/shatter}
for s in $seeds; do for v in $v0s; do
  SHATTER_EXP_GAMMA=$g $B simulate --radius $R --v0 $v --seed $s --set young_modulus=5e9 --set friction=0 --set disorder=0.5 --set eps_th=0.015 --set theta_th=0.55 --set weibull_k=3 --set series_every=1000 --json > /tmp/exp_${g}_${R}_${v}_${s}.json 2>/dev/null
  python3 -c "
import json,sys
d=json.load(open('/tmp/exp_${g}_${R}_${v}_${s}.json'))
o=d.get('observables',d)
def g(k):
    for kk in (k,):
        if kk in o: return o[kk]
    return None
print($g,$R,$v,$s, round(o['m_max']/o['m_total'],3), round(o['m_2nd']/o['m_total'],3), o['n_fragments'], flush=True)
" >> $out
done; done
