within PDO;
model ModalBeam "Clamped-free cantilever: M modal oscillators with a delta-kick input"
  parameter Integer M(min = 1, max = 100) = 2 "Number of modes, 1 <= M <= 100";
  parameter Real gamma(min = 0, unit = "1") = 0.005
    "Damping gamma of eq. (3), 0 <= gamma < 2*Omega_1^2 (dimensionless)";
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
equation
  assert(M >= 1 and M <= 100, "M = " + String(M) + " is invalid: allowed 1 <= M <= 100");
  assert(gamma >= 0 and gamma < 2*Omega[1]^2, "gamma = " + String(gamma)
    + " is invalid: allowed 0 <= gamma < 2*Omega_1^2 = 7.0320 (every mode under-damped)");
  assert(xi_s > 0 and xi_s <= 1, "xi_s = " + String(xi_s) + " is invalid: allowed 0 < xi_s <= 1");
  assert(xi_a > 0 and xi_a <= 1, "xi_a = " + String(xi_a) + " is invalid: allowed 0 < xi_a <= 1");
  assert(Ts > 0 and Ts <= 1e6, "Ts = " + String(Ts) + " is invalid: allowed 0 < Ts <= 1e6");
  for i in 1:M loop
    assert(x0[i] >= -1e150 and x0[i] <= 1e150, "x0[" + String(i) + "] = " + String(x0[i])
      + " is invalid: allowed -1e150 <= x0[i] <= 1e150");
    assert(xdot0[i] >= -1e150 and xdot0[i] <= 1e150, "xdot0[" + String(i) + "] = "
      + String(xdot0[i]) + " is invalid: allowed -1e150 <= xdot0[i] <= 1e150");
  end for;
  der(x) = xdot;
  der(xdot) = -gamma*xdot - (Omega .^ 4) .* x;
  y = psi_s*x;
  u_tip = psi_tip*x;
  when sample(0, Ts) then
    reinit(xdot, xdot + psi_a*impulse);
  end when;
  annotation (Documentation(info="<html>
<p>The beam of eq. (1)&ndash;(2) reduced to its first M linear modes (eq. (4)):
u(&xi;,&tau;) = &Sigma; x<sub>i</sub>(&tau;) &psi;<sub>i</sub>(&xi;), each mode a damped
oscillator (eq. (6))</p>
<p>d&sup2;x<sub>i</sub>/d&tau;&sup2; + &gamma; dx<sub>i</sub>/d&tau; + &Omega;<sub>i</sub><sup>4</sup>x<sub>i</sub>
= F<sub>i</sub>(&tau;), F<sub>i</sub> = &psi;<sub>i</sub>(&xi;<sub>a</sub>) &Sigma; J<sub>n</sub>
&delta;(&tau; &minus; nTs) (eqs. (7)&ndash;(8)).</p>
<p>A delta pulse is a jump of the modal velocities: at every sampling instant
&tau;<sub>n</sub> = nTs the velocity of mode i changes by &psi;<sub>i</sub>(&xi;<sub>a</sub>)&middot;J
with the current value of the input <code>impulse</code> (the FMU ModalBeam does the
same at the start of each doStep). Between the instants the motion is free. Outputs:
<code>y</code> = u(&xi;<sub>s</sub>), <code>u_tip</code> = u(1) and the modal states
<code>x</code>, <code>xdot</code>. Units: dimensionless (eq. (3)), <code>unit=\"1\"</code>;
deflections in beam lengths, time in &tau;.</p>
<p>Parameters, defaults and limits (the same as the Python package and the FMUs,
pdo_fmu.core.limits; an <code>assert</code> stops the simulation with the parameter,
its value and the allowed range):</p>
<table border=\"1\" cellspacing=\"0\" cellpadding=\"2\">
<tr><th>Parameter</th><th>Default</th><th>Allowed</th></tr>
<tr><td>M</td><td>2</td><td>1 &le; M &le; 100</td></tr>
<tr><td>gamma</td><td>0.005</td><td>0 &le; &gamma; &lt; 2&Omega;<sub>1</sub><sup>2</sup> &asymp; 7.032 (every mode under-damped, eq. (14))</td></tr>
<tr><td>xi_s, xi_a</td><td>1</td><td>0 &lt; &xi; &le; 1 (&psi;<sub>i</sub>(0) = 0: no sensing or actuation at the clamp)</td></tr>
<tr><td>Ts</td><td>0.33953365357471865</td><td>0 &lt; Ts &le; 10<sup>6</sup>; the default is
<a href=\"modelica://PDO.Functions.samplingPeriod\">samplingPeriod</a>(0.19, 0.005), the paper's Fig. 4</td></tr>
<tr><td>x0</td><td>(10<sup>&minus;3</sup>, 0, &hellip;)</td><td>|x0[i]| &le; 10<sup>150</sup></td></tr>
<tr><td>xdot0</td><td>0</td><td>|xdot0[i]| &le; 10<sup>150</sup></td></tr>
</table>
<p>Tool notes (rumoca 0.10.2): <code>reinit</code> is applied to the whole velocity
array, which that compiler requires; it is standard Modelica. rumoca does not enforce
<code>min</code>/<code>max</code>; the <code>assert</code>s do.</p>
</html>"));
end ModalBeam;
