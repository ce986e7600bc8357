within PDO;
model ModalBeam "Clamped-free cantilever: M modal oscillators with a delta-kick or finite-pulse input"
  parameter Integer M(min = 1, max = 100) = 2 "Number of modes, 1 <= M <= 100";
  parameter Real gamma[M](each min = 0, each unit = "1") = fill(0.005, M)
    "Damping gamma_i of mode i (eq. (3)), 0 <= gamma[i] < 2*Omega_1^2 (dimensionless)";
  parameter Real xi_s(min = 0, max = 1, unit = "1") = 1.0
    "Sensing point, 0 < xi_s <= 1 (0 = clamp, 1 = tip)";
  parameter Real xi_a(min = 0, max = 1, unit = "1") = 1.0
    "Actuation point, 0 < xi_a <= 1 (0 = clamp, 1 = tip)";
  parameter Real Ts(min = 0, max = 1e6, unit = "1") = 0.33953365357471865
    "Sampling period, 0 < Ts <= 1e6: the impulse is applied at t = n*Ts (dimensionless time; default: f1 = 0.19 at gamma = 0.005)";
  parameter Real x0[M](each min = -1e150, each max = 1e150, each unit = "1")
    = cat(1, {1e-3}, zeros(M - 1))
    "Modal positions at the start time (after the absent pulse there), |x0[i]| <= 1e150";
  parameter Real xdot0[M](each min = -1e150, each max = 1e150, each unit = "1") = zeros(M)
    "Modal velocities at the start time, |xdot0[i]| <= 1e150";
  parameter Real pulse_duration(min = 0, max = 1e6, unit = "1") = 0.0
    "Duration d of the force an impulse starts, J/d on [n*Ts, n*Ts + d) (0 = delta kick), 0 <= d < Ts";
  final parameter Real pulse_width(min = 0, max = 1, unit = "1")
    = if Ts > 0 then pulse_duration/Ts else 0.0
    "Pulse width delta = d/Ts, 0 <= delta < 1 (the pulse ends before the next one starts)";
  final parameter Real Omega[M](each unit = "1") = Functions.cantileverRoots(M)
    "Spatial frequencies Omega_i";
  final parameter Real psi_s[M](each unit = "1") = Functions.modeShapes(xi_s, M) "psi_i(xi_s)";
  final parameter Real psi_a[M](each unit = "1") = Functions.modeShapes(xi_a, M) "psi_i(xi_a)";
  final parameter Real psi_tip[M](each unit = "1") = Functions.modeShapes(1.0, M) "psi_i(1)";
  Interfaces.RealInput impulse(unit = "1") "Impulse J, applied at every sampling instant";
  Interfaces.RealOutput y(unit = "1") "Sensed deflection u(xi_s) = sum psi_i(xi_s) x_i";
  Interfaces.RealOutput u_tip(unit = "1") "Tip deflection u(1)";
  Real x[M](start = x0, each fixed = true, each unit = "1") "Modal positions (states)";
  Real xdot[M](start = xdot0, each fixed = true, each unit = "1") "Modal velocities (states)";
  discrete Real pulseForce(start = 0, fixed = true, unit = "1")
    "Force J/d of the pulse started at the last sampling instant (0 for the delta kick)";
  discrete Real pulseEnd(start = 0, fixed = true, unit = "1")
    "End time of the pulse started at the last sampling instant";
equation
  assert(M >= 1 and M <= 100, "M = " + String(M) + " is invalid: allowed 1 <= M <= 100");
  assert(pulse_duration >= 0 and pulse_duration <= 1e6, "pulse_duration = "
    + String(pulse_duration) + " is invalid: allowed 0 <= pulse_duration <= 1e6");
  assert(pulse_width >= 0 and pulse_width < 1, "pulse_width = " + String(pulse_width)
    + " is invalid: allowed 0 <= pulse_width < 1 (pulse_duration = " + String(pulse_duration)
    + " shorter than Ts = " + String(Ts) + ")");
  assert(xi_s > 0 and xi_s <= 1, "xi_s = " + String(xi_s) + " is invalid: allowed 0 < xi_s <= 1");
  assert(xi_a > 0 and xi_a <= 1, "xi_a = " + String(xi_a) + " is invalid: allowed 0 < xi_a <= 1");
  assert(Ts > 0 and Ts <= 1e6, "Ts = " + String(Ts) + " is invalid: allowed 0 < Ts <= 1e6");
  for i in 1:M loop
    assert(gamma[i] >= 0 and gamma[i] < 2*Omega[1]^2, "gamma[" + String(i) + "] = "
      + String(gamma[i]) + " is invalid: allowed 0 <= gamma[i] < 2*Omega_1^2 = 7.0320 (every mode under-damped)");
    assert(x0[i] >= -1e150 and x0[i] <= 1e150, "x0[" + String(i) + "] = " + String(x0[i])
      + " is invalid: allowed -1e150 <= x0[i] <= 1e150");
    assert(xdot0[i] >= -1e150 and xdot0[i] <= 1e150, "xdot0[" + String(i) + "] = "
      + String(xdot0[i]) + " is invalid: allowed -1e150 <= xdot0[i] <= 1e150");
  end for;
  der(x) = xdot;
  der(xdot) = -gamma .* xdot - (Omega .^ 4) .* x
    + psi_a*(if time < pulseEnd then pulseForce else 0.0);
  y = psi_s*x;
  u_tip = psi_tip*x;
  when sample(0, Ts) then
    reinit(xdot, xdot + psi_a*(if pulse_duration > 0 then 0.0 else impulse));
    pulseForce = if pulse_duration > 0 then impulse/max(pulse_duration, 1e-300) else 0.0;
    pulseEnd = time + pulse_duration;
  end when;
  annotation (Documentation(info="<html>
<p>The beam of eq. (1)&ndash;(2) reduced to its first M linear modes (eq. (4)):
u(&xi;,&tau;) = &Sigma; x<sub>i</sub>(&tau;) &psi;<sub>i</sub>(&xi;), each mode a damped
oscillator (eq. (6))</p>
<p>d&sup2;x<sub>i</sub>/d&tau;&sup2; + &gamma;<sub>i</sub> dx<sub>i</sub>/d&tau; + &Omega;<sub>i</sub><sup>4</sup>x<sub>i</sub>
= F<sub>i</sub>(&tau;), F<sub>i</sub> = &psi;<sub>i</sub>(&xi;<sub>a</sub>) &Sigma; J<sub>n</sub>
&delta;(&tau; &minus; nTs) (eqs. (7)&ndash;(8)).</p>
<p>A delta pulse is a jump of the modal velocities: at every sampling instant
&tau;<sub>n</sub> = nTs the velocity of mode i changes by &psi;<sub>i</sub>(&xi;<sub>a</sub>)&middot;J
with the current value of the input <code>impulse</code> (the FMU ModalBeam does the
same at the start of each doStep). Between the instants the motion is free. With
<code>pulse_duration</code> d &gt; 0 the impulse is a rectangular force instead: J/d on
[&tau;<sub>n</sub>, &tau;<sub>n</sub> + d), the same impulse J per pulse (docs/model.md &sect;10.1; the
loop's pulse width &delta; = d/Ts &lt; 1; the FMU integrates the same force exactly). Each
mode has its own damping &gamma;<sub>i</sub> (<code>gamma[i]</code>, default 0.005 for
every mode). Outputs:
<code>y</code> = u(&xi;<sub>s</sub>), <code>u_tip</code> = u(1) and the modal states
<code>x</code>, <code>xdot</code>. Units: dimensionless (eq. (3)), <code>unit=\"1\"</code>;
deflections in beam lengths, time in &tau;.</p>
<p>Parameters, defaults and limits (the same as the Python package and the FMUs,
pdo_fmu.core.limits; an <code>assert</code> stops the simulation with the parameter,
its value and the allowed range):</p>
<table border=\"1\" cellspacing=\"0\" cellpadding=\"2\">
<tr><th>Parameter</th><th>Default</th><th>Allowed</th></tr>
<tr><td>M</td><td>2</td><td>1 &le; M &le; 100</td></tr>
<tr><td>gamma[i]</td><td>0.005</td><td>0 &le; &gamma;<sub>i</sub> &lt; 2&Omega;<sub>1</sub><sup>2</sup> &asymp; 7.032 (every mode under-damped, eq. (14))</td></tr>
<tr><td>xi_s, xi_a</td><td>1</td><td>0 &lt; &xi; &le; 1 (&psi;<sub>i</sub>(0) = 0: no sensing or actuation at the clamp)</td></tr>
<tr><td>Ts</td><td>0.33953365357471865</td><td>0 &lt; Ts &le; 10<sup>6</sup>; the default is
<a href=\"modelica://PDO.Functions.samplingPeriod\">samplingPeriod</a>(0.19, 0.005), the paper's Fig. 4</td></tr>
<tr><td>x0</td><td>(10<sup>&minus;3</sup>, 0, &hellip;)</td><td>|x0[i]| &le; 10<sup>150</sup></td></tr>
<tr><td>xdot0</td><td>0</td><td>|xdot0[i]| &le; 10<sup>150</sup></td></tr>
<tr><td>pulse_duration</td><td>0</td><td>0 &le; d &le; 10<sup>6</sup> and d &lt; Ts (pulse_width = d/Ts &lt; 1)</td></tr>
</table>
<p>Tool notes (rumoca 0.10.2): <code>reinit</code> is applied to the whole velocity
array, which that compiler requires; it is standard Modelica. rumoca does not enforce
<code>min</code>/<code>max</code>; the <code>assert</code>s do.</p>
</html>"));
end ModalBeam;
