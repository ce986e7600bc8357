within PDO;
package Functions "Cantilever roots, mode shapes and the sampling period"
  annotation (Documentation(info="<html>
<p>Functions of the clamped-free beam (eq. (5)) and of the sampling convention:
<a href=\"modelica://PDO.Functions.cantileverRoots\">cantileverRoots</a>,
<a href=\"modelica://PDO.Functions.modeShapes\">modeShapes</a>,
<a href=\"modelica://PDO.Functions.samplingPeriod\">samplingPeriod</a>.</p>
</html>"));
end Functions;
