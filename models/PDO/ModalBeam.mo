within PDO;
model ModalBeam "Clamped-free cantilever: M modal oscillators with a delta-kick input"
  parameter Integer M(min = 1) = 2 "Number of modes";
  parameter Real gamma(min = 0) = 0.005 "Damping gamma of eq. (3) (dimensionless)";
  parameter Real xi_s(min = 0, max = 1) = 1 "Sensing point (0 = clamp, 1 = tip)";
  parameter Real xi_a(min = 0, max = 1) = 1 "Actuation point (0 = clamp, 1 = tip)";
  parameter Real Ts(min = 0) = 0.33953365357471865
    "Sampling period: the impulse is applied at t = n*Ts (dimensionless time)";
  parameter Real x0[M] = cat(1, {1e-3}, zeros(M - 1))
    "Modal positions at the start time (after the absent pulse there)";
  parameter Real xdot0[M] = zeros(M) "Modal velocities at the start time";
  final parameter Real Omega[M] = Functions.cantileverRoots(M) "Spatial frequencies Omega_i";
  final parameter Real psi_s[M] = Functions.modeShapes(xi_s, M) "psi_i(xi_s)";
  final parameter Real psi_a[M] = Functions.modeShapes(xi_a, M) "psi_i(xi_a)";
  final parameter Real psi_tip[M] = Functions.modeShapes(1.0, M) "psi_i(1)";
  Interfaces.RealInput impulse "Impulse J, applied at every sampling instant";
  Interfaces.RealOutput y "Sensed deflection u(xi_s) = sum psi_i(xi_s) x_i";
  Interfaces.RealOutput u_tip "Tip deflection u(1)";
  Real x[M](start = x0, each fixed = true) "Modal positions (states)";
  Real xdot[M](start = xdot0, each fixed = true) "Modal velocities (states)";
equation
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
<code>x</code>, <code>xdot</code>. Units: dimensionless (eq. (3)); deflections in beam
lengths.</p>
<p>Tool notes (rumoca 0.10.2): <code>reinit</code> is applied to the whole velocity
array, which that compiler requires; it is standard Modelica.</p>
</html>"));
end ModalBeam;
