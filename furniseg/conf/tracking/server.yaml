# Log to an MLflow tracking server (start one as the README shows).
uri: http://127.0.0.1:5000
experiment: furniseg
