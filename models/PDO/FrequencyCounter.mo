within PDO;
model FrequencyCounter "Read-out of the PDO bitstream's frequency, gate by gate (eq. (10) bits)"
  parameter Real Ts(min = 0, max = 1e6, unit = "1") = 0.33953365357471865
    "Sampling period of the bitstream, 0 < Ts <= 1e6 (the controller's; dimensionless time)";
  parameter Integer gate(min = 4, max = 1000000) = 1000
    "Gate N in samples, 4 <= N <= 1e6: one estimate per N bits";
  parameter Integer estimator(min = 0, max = 0) = 0
    "Estimator of each gate: 0 = sign-change counting (the FMUs also have 1, demodulating)";
  Interfaces.IntegerInput b "Bit of the bitstream (the controller's b), taken at every sampling instant";
  Interfaces.RealOutput f_osc(start = 0, fixed = true, unit = "1")
    "Oscillation frequency of the last complete gate, cycles per sample (0 before the first)";
  Interfaces.RealOutput frequency(unit = "1") "f_osc/Ts: cycles per unit of time";
  Interfaces.IntegerOutput valid(start = 0, fixed = true)
    "1 when f_osc is the estimate of a complete gate, 0 before the first";
  Interfaces.IntegerOutput gates(start = 0, fixed = true) "Number of complete gates so far";
protected
  discrete Integer n(start = 0, fixed = true) "Bits taken";
  discrete Integer prev(start = 0, fixed = true) "The last bit taken (0: none yet)";
  discrete Integer changes(start = 0, fixed = true) "Sign changes in the current gate";
  discrete Integer pairs(start = 0, fixed = true) "Pairs of bits in the current gate";
  discrete Integer bit(start = 1, fixed = true) "sgn(b) of the instant, sgn(0) = +1";
  discrete Integer c(start = 0, fixed = true) "Changes including this instant's bit";
  discrete Integer p(start = 0, fixed = true) "Pairs including this instant's bit";
  discrete Boolean last(start = false, fixed = true) "This instant's bit ends a gate";
equation
  assert(Ts > 0 and Ts <= 1e6, "Ts = " + String(Ts) + " is invalid: allowed 0 < Ts <= 1e6");
  assert(gate >= 4 and gate <= 1000000, "gate = " + String(gate)
    + " is invalid: allowed 4 <= gate <= 1000000");
  assert(estimator == 0, "estimator = " + String(estimator)
    + " is invalid: allowed one of 0 (the demodulating estimator 1 is the FMUs' only)");
  frequency = f_osc / Ts;
  when sample(0, Ts) then
    bit = if b >= 0 then 1 else -1;
    p = pre(pairs) + (if pre(prev) <> 0 then 1 else 0);
    c = pre(changes) + (if pre(prev) <> 0 and bit <> pre(prev) then 1 else 0);
    last = mod(pre(n) + 1, gate) == 0;
    n = pre(n) + 1;
    prev = bit;
    pairs = if last then 0 else p;
    changes = if last then 0 else c;
    valid = if last then (if p > 0 then 1 else 0) else pre(valid);
    f_osc = if last then (if p > 0 then c / (2 * p) else 0.0) else pre(f_osc);
    gates = if last then pre(gates) + 1 else pre(gates);
  end when;
  annotation (Documentation(info="<html>
<p>The read-out of the PDO's bitstream (the bits b<sub>n</sub> of eq. (10), the
<a href=\"modelica://PDO.PulseController\">PulseController</a>'s <code>b</code>): at every
sampling instant &tau;<sub>n</sub> = nTs the bit is taken as sgn(b), sgn(0) = +1, and grouped
in gates of N = <code>gate</code> samples (gate g: b<sub>gN</sub> &hellip;
b<sub>gN+N&minus;1</sub>). At a gate's last bit the estimate replaces the outputs:
sign-change counting, f<sub>osc</sub> = (changes b<sub>n</sub> &ne; b<sub>n&minus;1</sub>) /
(2 &middot; pairs), the pairs being the n of the gate with a bit before them (N, N &minus; 1 in
the first gate); <code>frequency</code> = f<sub>osc</sub>/Ts, <code>valid</code> = 1 from the
first complete gate, <code>gates</code> counts them. The same behaviour as the FrequencyCounter
FMU of pdo-fmu with <code>estimator = 0</code> (pdo_fmu.core.readout.count_gate; the FMUs'
demodulating estimator 1 is not in this block) and the same limits (pdo_fmu.core.limits; an
<code>assert</code> stops the simulation naming the value and the allowed range). Units:
dimensionless (eq. (3)).</p>
<p>Difference to the FMU: here the outputs change at the instant of the gate's last bit (a
discrete event), while the FMU shows them from the next communication point, after the step that
took that bit.</p>
</html>"));
end FrequencyCounter;
