within PDO.Interfaces;
connector IntegerOutput = output Integer "Connector with one output signal of type Integer"
  annotation (Documentation(info="<html><p>A causal Integer output.</p></html>"));
