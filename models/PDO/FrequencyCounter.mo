within PDO;
model FrequencyCounter "Read-out of the PDO bitstream's frequency, gate by gate (eq. (10) bits)"
  parameter Real Ts(min = 0, max = 1e6, unit = "1") = 0.33953365357471865
    "Sampling period of the bitstream, 0 < Ts <= 1e6 (the controller's; dimensionless time)";
  parameter Integer gate(min = 4, max = 1000000) = 1000
    "Gate N in samples, 4 <= N <= 1e6: one estimate per N bits";
  parameter Integer estimator(min = 0, max = 1) = 0
    "Estimator of each gate: 0 = sign-change counting, 1 = demodulating";
  Interfaces.IntegerInput b "Bit of the bitstream (the controller's b), taken at every sampling instant";
  Interfaces.RealOutput f_osc(start = 0, fixed = true, unit = "1")
    "Oscillation frequency of the last complete gate, cycles per sample (0 before the first)";
  Interfaces.RealOutput frequency(unit = "1") "f_osc/Ts: cycles per unit of time";
  Interfaces.IntegerOutput valid(start = 0, fixed = true)
    "1 when f_osc is a complete gate's valid estimate (0 before the first; demod: per gate)";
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
  final parameter Integer nBuf = if estimator == 1 then gate else 1
    "Bits kept: the gate's for the demodulating estimator, else 1";
  discrete Integer buf[nBuf](each start = 0, each fixed = true)
    "Demodulating: the last nBuf bits in sample order (at a gate's last bit, the gate)";
  discrete Real dm[5](each start = 0, each fixed = true, each unit = "1")
    "Demodulating: the last gate's Functions.demodGate {f, valid, fRef, phase, gates}";
equation
  assert(Ts > 0 and Ts <= 1e6, "Ts = " + String(Ts) + " is invalid: allowed 0 < Ts <= 1e6");
  assert(gate >= 4 and gate <= 1000000, "gate = " + String(gate)
    + " is invalid: allowed 4 <= gate <= 1000000");
  assert(estimator == 0 or estimator == 1, "estimator = " + String(estimator)
    + " is invalid: allowed one of 0, 1");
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
    // a shift register in one array equation, as the controller's delay line (rumoca
    // 0.10.2 refuses an indexed assignment in a when-algorithm)
    buf = cat(1, pre(buf[2:nBuf]), {bit});
    dm = if estimator == 1 and last then Functions.demodGate(buf, pre(dm[3]), pre(dm[4]),
      integer(pre(dm[5]))) else pre(dm);
    valid = if not last then pre(valid) elseif estimator == 1 then (if dm[2] > 0.5 then 1 else 0)
      else (if p > 0 then 1 else 0);
    f_osc = if not last then pre(f_osc) elseif estimator == 1 then dm[1]
      else (if p > 0 then c / (2 * p) else 0.0);
    gates = if last then pre(gates) + 1 else pre(gates);
  end when;
  annotation (Documentation(info="<html>
<p>The read-out of the PDO's bitstream (the bits b<sub>n</sub> of eq. (10), the
<a href=\"modelica://PDO.PulseController\">PulseController</a>'s <code>b</code>): at every
sampling instant &tau;<sub>n</sub> = nTs the bit is taken as sgn(b), sgn(0) = +1, and grouped
in gates of N = <code>gate</code> samples (gate g: b<sub>gN</sub> &hellip;
b<sub>gN+N&minus;1</sub>). At a gate's last bit the estimate replaces the outputs:</p>
<ul>
<li><code>estimator = 0</code>, sign-change counting: f<sub>osc</sub> = (changes
b<sub>n</sub> &ne; b<sub>n&minus;1</sub>) / (2 &middot; pairs), the pairs being the n of the
gate with a bit before them (N, N &minus; 1 in the first gate); always valid
(pdo_fmu.core.readout.count_gate).</li>
<li><code>estimator = 1</code>, demodulating: the phase of the bits' fundamental per gate at a
reference f<sub>ref</sub> acquired in the first gate, f<sub>osc</sub> from the phase advance
between gates; <code>valid</code> = 0 where the gate left the capture range, has no
fundamental or has no sign change (a latched loop: f<sub>osc</sub> = 0), and the next gate
acquires again
(<a href=\"modelica://PDO.Functions.demodGate\">Functions.demodGate</a>, the operations of
pdo_fmu.core.readout.demod_gate with readout's polynomials for sin, cos and atan2). The block
keeps the last N bits in a shift register (one array equation per instant, N numbers moved:
the cost of a sample grows with N).</li>
</ul>
<p><code>frequency</code> = f<sub>osc</sub>/Ts, <code>valid</code> = 1 from the first complete
gate for counting and per gate for demodulation, <code>gates</code> counts the gates. The same
behaviour as the FrequencyCounter FMU of pdo-fmu with the same <code>estimator</code> and the
same limits (pdo_fmu.core.limits; an <code>assert</code> stops the simulation naming the value
and the allowed range). Units: dimensionless (eq. (3)).</p>
<p>Difference to the FMU: here the outputs change at the instant of the gate's last bit (a
discrete event), while the FMU shows them from the next communication point, after the step that
took that bit.</p>
</html>"));
end FrequencyCounter;
