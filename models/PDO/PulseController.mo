within PDO;
model PulseController "1-bit quantiser and delay line of the Pulsed Digital Oscillator"
  parameter Real Ts(min = 0, max = 1e6, unit = "1") = 0.33953365357471865
    "Sampling period, 0 < Ts <= 1e6 (dimensionless time; default: f1 = 0.19 at gamma = 0.005)";
  parameter Integer L(min = 0, max = 1000) = 0
    "Extra loop delay in samples, 0 <= L <= 1000 (L+1 in total)";
  parameter Integer sigma(min = -1, max = 1) = 1 "Loop sign of eq. (8), -1 or +1";
  parameter Real F0(min = 0, max = 1e100, unit = "1") = 1e-3
    "Pulse strength F0 of eq. (8), 0 < F0 <= 1e100 (impulse per pulse)";
  parameter Integer b_pre(min = -1, max = 1) = 0
    "Bits before the start: -1, 0 (no pulse) or 1";
  parameter Real offset(min = -1e150, max = 1e150, unit = "1") = 0.0
    "Comparator offset y0: b = sgn(y - y0) (sgn(0) = +1), |y0| <= 1e150";
  Interfaces.RealInput y(unit = "1") "Sensed deflection, sampled at every sampling instant";
  Interfaces.RealOutput impulse(start = 0, fixed = true, unit = "1")
    "Impulse J_n = -sigma*F0*b_(n-L-1) of the last sampling instant (J_0 = 0)";
  Interfaces.IntegerOutput b(start = 1, fixed = true)
    "Bit sgn(y - offset) of the last sampling instant (+1 for y >= offset): the bitstream";
protected
  discrete Integer d[L + 1](start = fill(b_pre, L + 1), each fixed = true)
    "Delay line, newest bit first: b_(n-1) ... b_(n-L-1)";
equation
  assert(Ts > 0 and Ts <= 1e6, "Ts = " + String(Ts) + " is invalid: allowed 0 < Ts <= 1e6");
  assert(L >= 0 and L <= 1000, "L = " + String(L) + " is invalid: allowed 0 <= L <= 1000");
  assert(sigma == -1 or sigma == 1, "sigma = " + String(sigma)
    + " is invalid: allowed one of -1, 1");
  assert(F0 > 0 and F0 <= 1e100, "F0 = " + String(F0) + " is invalid: allowed 0 < F0 <= 1e100");
  assert(b_pre == -1 or b_pre == 0 or b_pre == 1, "b_pre = " + String(b_pre)
    + " is invalid: allowed one of -1, 0, 1");
  assert(offset >= -1e150 and offset <= 1e150, "offset = " + String(offset)
    + " is invalid: allowed -1e150 <= offset <= 1e150");
  when sample(0, Ts) then
    b = if y >= offset then 1 else -1;
    impulse = if time < 0.5*Ts then 0.0 else -sigma*F0*pre(d[L + 1]);
    d = cat(1, {b}, pre(d[1:L]));
  end when;
  annotation (Documentation(info="<html>
<p>At every sampling instant &tau;<sub>n</sub> = nTs the controller samples
b<sub>n</sub> = sgn(y &minus; y<sub>0</sub>) with sgn(0) = +1 (eq. (10); y<sub>0</sub> the
comparator offset <code>offset</code>, 0 by default) and outputs the impulse of
eq. (8), J<sub>n</sub> = &minus;&sigma;F<sub>0</sub>b<sub>n&minus;L&minus;1</sub>: L+1
samples of loop delay (Fig. 1). J<sub>0</sub> = 0 (the initial state of the beam is the
state after the pulse at &tau;<sub>0</sub>); the bits before the start,
b<sub>&minus;L</sub> &hellip; b<sub>&minus;1</sub>, are <code>b_pre</code>. Connect
<code>impulse</code> to <a href=\"modelica://PDO.ModalBeam\">ModalBeam</a>.impulse and
<code>y</code> to ModalBeam.y. Units: dimensionless (eq. (3)), <code>unit=\"1\"</code>.</p>
<p>Parameters, defaults and limits (the same as the Python package and the FMUs,
pdo_fmu.core.limits; an <code>assert</code> stops the simulation with the parameter,
its value and the allowed range):</p>
<table border=\"1\" cellspacing=\"0\" cellpadding=\"2\">
<tr><th>Parameter</th><th>Default</th><th>Allowed</th></tr>
<tr><td>Ts</td><td>0.33953365357471865</td><td>0 &lt; Ts &le; 10<sup>6</sup>; the default is
<a href=\"modelica://PDO.Functions.samplingPeriod\">samplingPeriod</a>(0.19, 0.005), the paper's Fig. 4</td></tr>
<tr><td>L</td><td>0</td><td>0 &le; L &le; 1000</td></tr>
<tr><td>sigma</td><td>+1</td><td>&minus;1 or +1</td></tr>
<tr><td>F0</td><td>10<sup>&minus;3</sup></td><td>0 &lt; F<sub>0</sub> &le; 10<sup>100</sup></td></tr>
<tr><td>b_pre</td><td>0</td><td>&minus;1, 0 (no pulse) or +1</td></tr>
<tr><td>offset</td><td>0</td><td>|y<sub>0</sub>| &le; 10<sup>150</sup></td></tr>
</table>
<p>Difference to the FMU PulseController: here <code>impulse</code> and <code>b</code>
are discrete and hold their value between instants (the beam uses the impulse only at
the instants); the FMU outputs 0 between instants and b = sgn(y) of the current input.</p>
<p>Loop sign: with this form of eq. (8) the paper's oscillations (Figs. 4&ndash;5) need
&sigma; = +1: mode i gains energy iff &sigma;&psi;<sub>i</sub>(&xi;<sub>a</sub>)&psi;<sub>i</sub>(&xi;<sub>s</sub>)
sin(2&pi;f<sub>i</sub>(L+1)) &gt; 0 (pdo-fmu README, &quot;Loop sign&quot;).</p>
<p>Tool notes (rumoca 0.10.2): the delay line is written as one array equation
<code>d = cat(1, {b}, pre(d[1:L]))</code>, since element-wise equations on discrete
arrays inside <code>when</code> do not compile there; the instants are
<code>sample(0, Ts)</code>. Both are standard Modelica. rumoca does not enforce
<code>min</code>/<code>max</code>; the <code>assert</code>s do.</p>
</html>"));
end PulseController;
