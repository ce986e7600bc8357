within PDO.Functions;
function samplingPeriod "Sampling period Ts for a sample ratio f1 of mode 1"
  input Real f1(min = 0, unit = "1") "Sample ratio of mode 1 (damped cycles per sample)";
  input Real gamma(min = 0, unit = "1") "Damping gamma of eq. (3)";
  output Real Ts(unit = "1") "Sampling period (dimensionless time)";
protected
  Real Omega1[1](each unit = "1") = cantileverRoots(1) "Omega_1";
  Real w0(unit = "1") "Omega_1^2";
  Real a(unit = "1") "Half the damping";
algorithm
  w0 := Omega1[1]*Omega1[1];
  assert(gamma >= 0 and gamma < 2*w0, "gamma = " + String(gamma)
    + " is invalid: allowed 0 <= gamma < 2*Omega_1^2 = 7.0320 (every mode under-damped)");
  assert(f1 > 0, "f1 = " + String(f1) + " is invalid: allowed 0 < f1");
  a := 0.5*gamma;
  Ts := 2*3.141592653589793*f1/sqrt((w0 - a)*(w0 + a));
  annotation (Documentation(info="<html>
<p>Ts = 2&pi; f<sub>1</sub>/&omega;<sub>d,1</sub> with &omega;<sub>d,1</sub> =
&Omega;<sub>1</sub><sup>2</sup>&radic;(1 &minus; &rho;<sub>1</sub><sup>2</sup>),
&rho;<sub>1</sub> = &gamma;/(2&Omega;<sub>1</sub><sup>2</sup>): the consistent reading
of eq. (14), in which f<sub>i</sub> = &omega;<sub>d,i</sub>Ts/(2&pi;) are cycles of damped
motion per sample (the paper's &quot;Ts = 1/fs&quot; holds only for an angular fs).</p>
<p>Limits: 0 &lt; f<sub>1</sub> and 0 &le; &gamma; &lt; 2&Omega;<sub>1</sub><sup>2</sup>
(every mode under-damped), as in the Python package (pdo_fmu.core.limits). Tool note
(rumoca 0.10.2): the function is evaluated while compiling and its <code>assert</code>s are
not reported there; an f<sub>1</sub> &le; 0 still fails, as the sampling period
Ts &le; 0 of <code>sample(0, Ts)</code> or the <code>assert</code> on Ts of the components.</p>
</html>"));
end samplingPeriod;
