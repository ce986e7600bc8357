within PDO;
package Functions "Cantilever roots, mode shapes, the sampling period and the read-out's estimator"
  annotation (Documentation(info="<html>
<p>Functions of the clamped-free beam (eq. (5)) and of the sampling convention:
<a href=\"modelica://PDO.Functions.cantileverRoots\">cantileverRoots</a>,
<a href=\"modelica://PDO.Functions.modeShapes\">modeShapes</a>,
<a href=\"modelica://PDO.Functions.samplingPeriod\">samplingPeriod</a>; and the demodulating
estimator of the <a href=\"modelica://PDO.FrequencyCounter\">FrequencyCounter</a> on the
eq. (10) bits, pdo_fmu.core.readout's operations:
<a href=\"modelica://PDO.Functions.sincosTurns\">sincosTurns</a>,
<a href=\"modelica://PDO.Functions.phaseTurns\">phaseTurns</a>,
<a href=\"modelica://PDO.Functions.gatePhasor\">gatePhasor</a>,
<a href=\"modelica://PDO.Functions.demodGate\">demodGate</a>.</p>
</html>"));
end Functions;
