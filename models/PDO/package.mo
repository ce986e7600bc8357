within;
package PDO "Pulsed Digital Oscillator: MEMS cantilever modes in a 1-bit pulse loop"
  annotation (Documentation(info="<html>
<p>The reduced-order model of a clamped-free MEMS cantilever in a Pulsed Digital
Oscillator (PDO), after <i>Excitation of Multiple Spatial Modes of a MEMS Cantilever
in the Pulsed Digital Oscillator</i>. Everything is dimensionless as in eq. (3) of the
paper: axial coordinate &xi; = x/l (0 = clamp, 1 = tip), time &tau; = t/(l<sup>2</sup>
&radic;(&rho;A/EI)), damping &gamma; = c l<sup>2</sup>/&radic;(&rho;A EI), deflection
u = w/l.</p>
<p>Components: <a href=\"modelica://PDO.ModalBeam\">ModalBeam</a> (M modal oscillators,
eq. (6), with a delta-kick input), <a href=\"modelica://PDO.PulseController\">PulseController</a>
(1-bit quantiser and delay line, eq. (8)), the functions of
<a href=\"modelica://PDO.Functions\">Functions</a> (roots &Omega;<sub>i</sub>, mode shapes
&psi;<sub>i</sub>, sampling period) and <a href=\"modelica://PDO.Examples\">Examples</a>.
The same beam and controller exist as FMI 2.0 co-simulation FMUs (pdo-fmu build); the
package is verified against them and against the closed-form map of eq. (13).</p>
<p>The package uses no Modelica Standard Library (the test tools here do not have it):
it declares its own connectors in <a href=\"modelica://PDO.Interfaces\">Interfaces</a>
and writes &pi; as a literal.</p>
</html>"));
end PDO;
