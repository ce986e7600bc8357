within PDO;
package Interfaces "Connectors of the PDO package (no Modelica Standard Library)"
  annotation (Documentation(info="<html>
<p>Causal signal connectors, declared here because the Modelica Standard Library is
not used by this package.</p>
</html>"));
end Interfaces;
