within PDO.Functions;
function samplingPeriod "Sampling period Ts for a sample ratio f1 of mode 1"
  input Real f1(min = 0) "Sample ratio of mode 1 (damped cycles per sample)";
  input Real gamma(min = 0) "Damping gamma of eq. (3)";
  output Real Ts "Sampling period (dimensionless time)";
protected
  Real Omega1[1] = cantileverRoots(1) "Omega_1";
  Real w0 "Omega_1^2";
  Real a "Half the damping";
algorithm
  w0 := Omega1[1]*Omega1[1];
  a := 0.5*gamma;
  Ts := 2*3.141592653589793*f1/sqrt((w0 - a)*(w0 + a));
  annotation (Documentation(info="<html>
<p>Ts = 2&pi; f<sub>1</sub>/&omega;<sub>d,1</sub> with &omega;<sub>d,1</sub> =
&Omega;<sub>1</sub><sup>2</sup>&radic;(1 &minus; &rho;<sub>1</sub><sup>2</sup>),
&rho;<sub>1</sub> = &gamma;/(2&Omega;<sub>1</sub><sup>2</sup>): the consistent reading
of eq. (14), in which f<sub>i</sub> = &omega;<sub>d,i</sub>Ts/(2&pi;) are cycles of damped
motion per sample (the paper's &quot;Ts = 1/fs&quot; holds only for an angular fs).</p>
</html>"));
end samplingPeriod;
